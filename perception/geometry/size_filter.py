"""Per-track filtered angular size: a target's metric size does not change, so its box's jitter can.

Range from a box is ``size / angular size``; every frame's box carries its own error (a pixel of
quantisation, the detector's margin, a wing beat or a rotor disc turning edge-on), which a per-frame
range passes on in full. The log of the angular size of one target changes only as its range does, and
range changes smoothly, so a constant-rate Kalman filter on ``log theta`` (state: the log angular
size and its rate, 1/s) averages the per-frame error away and still follows an approaching or receding
target without lag. Its posterior spread replaces the single box's in the range's sigma.

A measurement too far from the prediction (the tracker handed the ID to another target, or the target
turned from edge-on to broadside in one frame) restarts the filter there: one target's size is never
blended with another's.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

from perception.geometry.config import SizeFilterConfig


@dataclass
class _LogSizeState:
    """Kalman state of one track: log angular size ``l``, its rate ``v`` (1/s), covariance, time."""

    l: float  # noqa: E741 - the state's conventional name
    v: float
    p00: float
    p01: float
    p11: float
    t: float


class AngularSizeFilter:
    """Filtered angular size per track id (one instance per camera stream)."""

    def __init__(self, cfg: SizeFilterConfig) -> None:
        self.cfg = cfg
        self._states: dict[int, _LogSizeState] = {}
        self._last_prune = -math.inf

    def __len__(self) -> int:
        return len(self._states)

    def _start(self, track_id: int, z: float, r2: float, t: float) -> tuple[float, float]:
        s0 = self.cfg.initial_rate_sigma
        self._states[track_id] = _LogSizeState(z, 0.0, r2, 0.0, s0 * s0, t)
        return math.exp(z), math.sqrt(r2)

    def update(
        self, track_id: int, t: float, theta: float, theta_sigma_rel: float, measured: bool = True
    ) -> tuple[float, float]:
        """Filtered ``(theta, relative 1-sigma)`` of ``track_id`` at time ``t`` (s).

        ``theta``: this frame's angular size (rad); ``theta_sigma_rel``: its pixel error, relative.
        ``measured``: False when the box is the tracker's prediction (no detection this frame), which
        is not fed back into the filter (the prediction alone is reported).
        """
        cfg = self.cfg
        self._prune(t)
        z = math.log(theta)
        r2 = theta_sigma_rel**2 + cfg.box_sigma_rel**2
        st = self._states.get(track_id)
        if st is None or t - st.t > cfg.max_gap_s or t < st.t:
            return self._start(track_id, z, r2, t)
        dt = t - st.t
        # Predict: constant rate, white noise on the rate (continuous-time, density q).
        q = cfg.rate_noise**2
        l_p = st.l + st.v * dt
        p00 = st.p00 + 2.0 * dt * st.p01 + dt * dt * st.p11 + q * dt**3 / 3.0
        p01 = st.p01 + dt * st.p11 + q * dt * dt / 2.0
        p11 = st.p11 + q * dt
        if not measured:
            self._states[track_id] = _LogSizeState(l_p, st.v, p00, p01, p11, t)
            return math.exp(l_p), math.sqrt(p00)
        s = p00 + r2
        innov = z - l_p
        if innov * innov > cfg.restart_sigma**2 * s:
            return self._start(track_id, z, r2, t)
        k0, k1 = p00 / s, p01 / s
        new = _LogSizeState(
            l_p + k0 * innov,
            st.v + k1 * innov,
            (1.0 - k0) * p00,
            (1.0 - k0) * p01,
            p11 - k1 * p01,
            t,
        )
        self._states[track_id] = new
        return math.exp(new.l), math.sqrt(max(new.p00, 0.0))

    def _prune(self, t: float) -> None:
        """Forget tracks not seen for ``max_gap_s`` (at most once per ``max_gap_s``)."""
        if t - self._last_prune < self.cfg.max_gap_s:
            return
        self._last_prune = t
        old = [k for k, st in self._states.items() if t - st.t > self.cfg.max_gap_s]
        for k in old:
            del self._states[k]
