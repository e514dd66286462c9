"""Time-ordered buffer of attitude samples with interpolation at frame timestamps."""

from __future__ import annotations

import bisect
import logging
import math
import threading

import numpy as np

from perception.geometry.rotations import euler_to_matrix, matrix_to_euler, matrix_to_quat, quat_to_matrix
from perception.types import Attitude

log = logging.getLogger(__name__)


def slerp(q0: np.ndarray, q1: np.ndarray, u: float) -> np.ndarray:
    """Spherical linear interpolation between unit quaternions (w, x, y, z), shortest path."""
    dot = float(np.dot(q0, q1))
    if dot < 0.0:
        q1, dot = -q1, -dot
    if dot > 1.0 - 1e-10:
        # Nearly parallel: lerp is exact to float precision and avoids dividing by sin(~0).
        q = q0 + u * (q1 - q0)
        return q / np.linalg.norm(q)
    theta = math.acos(min(1.0, dot))
    s = math.sin(theta)
    return (math.sin((1.0 - u) * theta) / s) * q0 + (math.sin(u * theta) / s) * q1


def _unit_quat(q: tuple[float, float, float, float]) -> np.ndarray:
    a = np.asarray(q, dtype=float)
    return a / np.linalg.norm(a)


def interpolate_attitude(a: Attitude, b: Attitude, t: float, extrapolate: bool = False) -> Attitude:
    """Attitude at ``t`` between samples ``a`` and ``b`` (slerp for vehicle and gimbal orientation).

    With ``extrapolate`` a ``t`` after ``b`` continues both rotations at the angular velocity
    from ``a`` to ``b`` (slerp past u = 1); rates are then held at ``b``'s.
    """
    dt = b.timestamp - a.timestamp
    u = 0.0 if dt <= 0 else max(0.0, (t - a.timestamp) / dt)
    if not extrapolate:
        u = min(1.0, u)
    qa = np.array(matrix_to_quat(euler_to_matrix(a.roll, a.pitch, a.yaw)))
    qb = np.array(matrix_to_quat(euler_to_matrix(b.roll, b.pitch, b.yaw)))
    roll, pitch, yaw = matrix_to_euler(quat_to_matrix(slerp(qa, qb, u)))
    near = a if u < 0.5 else b
    gq = near.gimbal_q
    if a.gimbal_q is not None and b.gimbal_q is not None and a.gimbal_frame == b.gimbal_frame:
        gq = tuple(float(v) for v in slerp(_unit_quat(a.gimbal_q), _unit_quat(b.gimbal_q), u))
    return Attitude(
        timestamp=t,
        roll=roll,
        pitch=pitch,
        yaw=yaw,
        rollspeed=a.rollspeed + min(u, 1.0) * (b.rollspeed - a.rollspeed),
        pitchspeed=a.pitchspeed + min(u, 1.0) * (b.pitchspeed - a.pitchspeed),
        yawspeed=a.yawspeed + min(u, 1.0) * (b.yawspeed - a.yawspeed),
        gimbal_q=gq,
        gimbal_frame=near.gimbal_frame,
    )


class AttitudeBuffer:
    """Thread-safe ring of attitude samples, queried by time.

    ``push`` drops non-finite and out-of-order samples (counted in ``rejected_nonfinite`` /
    ``rejected_out_of_order``, with a rate-limited warning). ``at`` interpolates.
    """

    def __init__(self, max_samples: int = 1024, max_extrapolation_s: float = 0.1) -> None:
        if max_samples < 2:
            raise ValueError(f"max_samples must be >= 2, got {max_samples}")
        self.max_samples = max_samples
        # Frames often arrive slightly after the newest telemetry sample (link latency); holding
        # the last attitude would then lag a 20 deg/s pan by several pixels. 0 disables.
        self.max_extrapolation_s = max_extrapolation_s
        self._times: list[float] = []
        self._samples: list[Attitude] = []
        self._lock = threading.Lock()
        self.rejected_nonfinite = 0
        self.rejected_out_of_order = 0

    def __len__(self) -> int:
        return len(self._samples)

    def _warn(self, what: str, count: int, att: Attitude) -> None:
        # Powers of two keep a dead or garbage telemetry stream from flooding the log.
        if count & (count - 1) == 0:
            log.warning(
                "AttitudeBuffer: dropped %d %s attitude sample(s) (latest t=%r)", count, what, att.timestamp
            )

    def push(self, att: Attitude) -> bool:
        """Add a sample; returns False (and counts it) when it was rejected."""
        if not att.is_finite() or not _gimbal_ok(att):
            self.rejected_nonfinite += 1
            self._warn("non-finite", self.rejected_nonfinite, att)
            return False
        with self._lock:
            if self._times and att.timestamp <= self._times[-1]:
                self.rejected_out_of_order += 1
                self._warn("out-of-order", self.rejected_out_of_order, att)
                return False
            self._times.append(att.timestamp)
            self._samples.append(att)
            if len(self._samples) > 2 * self.max_samples:
                # Trimming in chunks keeps push amortised O(1).
                del self._times[: -self.max_samples]
                del self._samples[: -self.max_samples]
        return True

    def clear(self) -> None:
        """Forget every sample (e.g. after an autopilot reboot makes the time base jump)."""
        with self._lock:
            self._times.clear()
            self._samples.clear()

    def at(self, t: float, max_age_s: float = 0.2) -> Attitude | None:
        """Attitude interpolated at ``t``.

        Returns None when the buffer is empty, when ``t`` lies more than ``max_age_s`` before the
        first or after the last sample, or when it falls in a gap where both neighbours are older
        than ``max_age_s``. After the newest sample (up to ``max_age_s``) the rotation of the last
        two samples is continued for at most ``max_extrapolation_s``, vehicle and gimbal alike;
        before the oldest sample that sample is returned, retimed to ``t``.
        """
        if not math.isfinite(t):
            return None
        with self._lock:
            if not self._times:
                return None
            i = bisect.bisect_left(self._times, t)
            if i == 0:
                first = self._samples[0]
                return _retimed(first, t) if first.timestamp - t <= max_age_s else None
            if i == len(self._times):
                last = self._samples[-1]
                if t - last.timestamp > max_age_s:
                    return None
                prev = self._samples[-2] if len(self._samples) > 1 else None
                gap = last.timestamp - prev.timestamp if prev is not None else math.inf
                if prev is None or self.max_extrapolation_s <= 0 or gap > max_age_s:
                    return _retimed(last, t)
                t_ex = min(t, last.timestamp + self.max_extrapolation_s)
                return _retimed(interpolate_attitude(prev, last, t_ex, extrapolate=True), t)
            a, b = self._samples[i - 1], self._samples[i]
        if t - a.timestamp > max_age_s and b.timestamp - t > max_age_s:
            return None
        return interpolate_attitude(a, b, t)


def _gimbal_ok(att: Attitude) -> bool:
    if att.gimbal_q is None:
        return True
    return sum(v * v for v in att.gimbal_q) > 1e-12


def _retimed(att: Attitude, t: float) -> Attitude:
    return Attitude(
        t,
        att.roll,
        att.pitch,
        att.yaw,
        att.rollspeed,
        att.pitchspeed,
        att.yawspeed,
        att.gimbal_q,
        att.gimbal_frame,
    )
