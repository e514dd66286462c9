"""The rendered camera's yaw rate, shared by the SITL-replay scenario tests."""

from __future__ import annotations

import math

import numpy as np


def camera_yaw_rate_deg(sc, t: float, h: float = 0.05) -> float:
    """Yaw rate (deg/s) of scenario ``sc``'s optical axis in NED at time ``t`` (central difference)."""

    def fwd(tt: float) -> np.ndarray:
        return sc.camera_at(tt).R_ned_from_cam[:, 2]  # optical axis in NED

    a, b = fwd(t - h), fwd(t + h)
    da = math.atan2(b[1], b[0]) - math.atan2(a[1], a[0])
    da = (da + math.pi) % (2 * math.pi) - math.pi
    return math.degrees(da / (2 * h))
