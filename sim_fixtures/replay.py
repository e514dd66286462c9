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
def _logged_attitude(tlog: Path) -> tuple[np.ndarray, np.ndarray]:
    """(t from 0, roll/pitch/unwrapped yaw) of a log; parsed once per process (~0.4 s a log), as
    benchmarks build the same scenario once per modality and cue set."""
    from mavlink_bridge.tlog import read_tlog

    samples = read_tlog(tlog)
    t = np.array([a.timestamp for a, _ in samples], float)
    rpy = np.stack(
        [
            np.array([a.roll for a, _ in samples], float),
            np.array([a.pitch for a, _ in samples], float),
            np.unwrap(np.array([a.yaw for a, _ in samples], float)),
        ],
        axis=1,
    )
    t.flags.writeable = rpy.flags.writeable = False  # shared between scenarios
    return t, rpy


@lru_cache(maxsize=8)
def _logged_gimbal(tlog: Path) -> tuple[np.ndarray, np.ndarray]:
    """(t from 0, body-relative gimbal roll/pitch/unwrapped yaw) at each ATTITUDE of a log.

    Each ATTITUDE carries the newest GIMBAL_DEVICE_ATTITUDE_STATUS before it (20 Hz held at 50 Hz),
    so a servo mount's commanded step stays a step between two samples 20 ms apart.
    """
    from mavlink_bridge.tlog import read_tlog
    from perception.geometry.rotations import matrix_to_euler, quat_to_matrix

    samples = read_tlog(tlog)
    t = np.array([a.timestamp for a, _ in samples], float)
    rpy = np.array(
        [
            matrix_to_euler(quat_to_matrix(a.gimbal_q)) if a.gimbal_q is not None else (0.0, 0.0, 0.0)
            for a, _ in samples
        ],
        float,
    )
    rpy[:, 2] = np.unwrap(rpy[:, 2])
    t.flags.writeable = rpy.flags.writeable = False
    return t, rpy


class AttitudeReplay:
    """``euler(t)`` (roll, pitch, yaw rad) of the vehicle, log time ``t0 + t``, linearly interpolated.

    Yaw is unwrapped so that interpolation never crosses the +-pi seam the short way round.
    """

    def __init__(self, tlog: str | Path, t0: float) -> None:
        t, self.rpy = _logged_attitude(Path(tlog).resolve())
        self.t = t - float(t0)

    def __call__(self, t: float) -> np.ndarray:
        return np.array([np.interp(t, self.t, self.rpy[:, k]) for k in range(3)])


class GimbalReplay:
    """``euler(t)`` (roll, pitch, yaw rad) of the logged gimbal relative to the vehicle body, log time
    ``t0 + t``, with ``pitch_offset`` added (the logs' mount looks at the ground; the replay raises it
    to the horizon, where airborne targets are)."""

    def __init__(self, tlog: str | Path, t0: float, pitch_offset: float = 0.0) -> None:
        t, self.rpy = _logged_gimbal(Path(tlog).resolve())
        self.t = t - float(t0)
        self.pitch_offset = float(pitch_offset)

    def __call__(self, t: float) -> np.ndarray:
        g = np.array([np.interp(t, self.t, self.rpy[:, k]) for k in range(3)])
        g[1] += self.pitch_offset
        return g
