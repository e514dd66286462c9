"""Vehicle attitude replayed from a real ArduPilot SITL telemetry log (``sim_fixtures/sitl_logs``).

The suite's own camera motions are smooth and follow the targets; these replays give the camera the
yaw sweeps, sharp turns and tilts a real autopilot flies, independent of where the targets are: the
case ego-motion compensation exists for.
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
    from sim_fixtures.fake_autopilot import telemetry_from_tlog

    samples = telemetry_from_tlog(tlog)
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


class AttitudeReplay:
    """``euler(t)`` (roll, pitch, yaw rad) of the vehicle, log time ``t0 + t``, linearly interpolated.

    Yaw is unwrapped so that interpolation never crosses the +-pi seam the short way round.
    """

    def __init__(self, tlog: str | Path, t0: float) -> None:
        t, self.rpy = _logged_attitude(Path(tlog).resolve())
        self.t = t - float(t0)

    def __call__(self, t: float) -> np.ndarray:
        return np.array([np.interp(t, self.t, self.rpy[:, k]) for k in range(3)])
