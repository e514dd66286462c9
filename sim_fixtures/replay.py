"""Vehicle attitude replayed from a real ArduPilot SITL telemetry log (``sim_fixtures/sitl_logs``).

The suite's own camera motions are smooth and follow the targets; these replays give the camera the
yaw sweeps, sharp turns, tilts and gimbal moves a real autopilot flies, independent of where the
targets are: the case ego-motion compensation exists for.
"""

from __future__ import annotations

from functools import lru_cache
from pathlib import Path

import numpy as np

SITL_LOG_DIR = Path(__file__).resolve().parent / "sitl_logs"


@lru_cache(maxsize=8)
def _logged(tlog: Path) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """(t from 0, vehicle roll/pitch/unwrapped yaw, body-relative gimbal roll/pitch/unwrapped yaw) at
    each ATTITUDE of a log; parsed once per process (~0.4 s a log), as benchmarks build the same
    scenario once per modality and cue set, and T1 and T3 fly the same log.

    Each ATTITUDE carries the newest GIMBAL_DEVICE_ATTITUDE_STATUS before it (20 Hz held at 50 Hz),
    so a servo mount's commanded step stays a step between two samples 20 ms apart.
    """
    from mavlink_bridge.tlog import read_tlog
    from perception.geometry.rotations import matrix_to_euler, quat_to_matrix

    samples = read_tlog(tlog)
    t = np.array([a.timestamp for a, _ in samples], float)
    vehicle = np.array([(a.roll, a.pitch, a.yaw) for a, _ in samples], float)
    gimbal = np.array(
        [
            matrix_to_euler(quat_to_matrix(a.gimbal_q)) if a.gimbal_q is not None else (0.0, 0.0, 0.0)
            for a, _ in samples
        ],
        float,
    )
    for rpy in (vehicle, gimbal):
        rpy[:, 2] = np.unwrap(rpy[:, 2])
    for arr in (t, vehicle, gimbal):
        arr.flags.writeable = False  # shared between scenarios
    return t, vehicle, gimbal


class _Replay:
    """``euler(t)`` (roll, pitch, yaw rad) from logged samples, log time ``t0 + t``, linearly
    interpolated; yaw is unwrapped so that interpolation never crosses the +-pi seam the short way."""

    def __init__(self, t: np.ndarray, rpy: np.ndarray, t0: float) -> None:
        self.t = t - float(t0)
        self.rpy = rpy

    def __call__(self, t: float) -> np.ndarray:
        return np.array([np.interp(t, self.t, self.rpy[:, k]) for k in range(3)])


class AttitudeReplay(_Replay):
    """The vehicle's attitude of a log."""

    def __init__(self, tlog: str | Path, t0: float) -> None:
        t, vehicle, _ = _logged(Path(tlog).resolve())
        super().__init__(t, vehicle, t0)


class GimbalReplay(_Replay):
    """The logged gimbal relative to the vehicle body, with ``pitch_offset`` added (the logs' mount
    looks at the ground; the replay raises it to the horizon, where airborne targets are)."""

    def __init__(self, tlog: str | Path, t0: float, pitch_offset: float = 0.0) -> None:
        t, _, gimbal = _logged(Path(tlog).resolve())
        super().__init__(t, gimbal, t0)
        self.pitch_offset = float(pitch_offset)

    def __call__(self, t: float) -> np.ndarray:
        g = super().__call__(t)
        g[1] += self.pitch_offset
        return g
