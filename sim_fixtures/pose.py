"""Analytic camera-platform motion: position, vehicle attitude and gimbal as functions of time.

Frames and telemetry are sampled from the same functions, so the attitude a frame was rendered
with and the attitude the telemetry reports at that instant agree exactly.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from perception.geometry.rotations import euler_to_matrix, gimbal_euler_to_quat
from perception.types import Attitude, VehiclePosition

EARTH_RADIUS_M = 6378137.0
HOME_LAT_DEG = 57.6898  # a field near Gothenburg; any origin works
HOME_LON_DEG = 11.9742
HOME_ALT_AMSL_M = 20.0

Vec3Fn = Callable[[float], np.ndarray]
ScalarFn = Callable[[float], float]


def ned_to_geodetic(ned: np.ndarray) -> tuple[float, float, float]:
    """Flat-earth conversion of a NED offset from home (ground level) to lat, lon, alt AMSL."""
    lat = HOME_LAT_DEG + math.degrees(float(ned[0]) / EARTH_RADIUS_M)
    lon = HOME_LON_DEG + math.degrees(float(ned[1]) / (EARTH_RADIUS_M * math.cos(math.radians(HOME_LAT_DEG))))
    return lat, lon, HOME_ALT_AMSL_M - float(ned[2])


@dataclass(frozen=True)
class Vibration:
    """Sum of sinusoids added to roll/pitch/yaw: rotor vibration and wind jitter of a hovering UAV."""

    freqs: np.ndarray  # (3, n) Hz
    amps: np.ndarray  # (3, n) rad
    phases: np.ndarray  # (3, n) rad

    @classmethod
    def random(cls, rng: np.random.Generator, amplitude_rad: float = 0.003, n: int = 4) -> Vibration:
        """Seeded jitter: a slow wind sway plus faster airframe vibration."""
        freqs = np.concatenate([rng.uniform(0.2, 1.2, (3, 1)), rng.uniform(2.0, 14.0, (3, n - 1))], axis=1)
        amps = amplitude_rad * np.concatenate(
            [rng.uniform(0.6, 1.0, (3, 1)), rng.uniform(0.1, 0.4, (3, n - 1))], axis=1
        )
        return cls(freqs, amps, rng.uniform(0, 2 * math.pi, (3, n)))

    @classmethod
    def none(cls) -> Vibration:
        z = np.zeros((3, 1))
        return cls(z, z, z)

    def __call__(self, t: float) -> np.ndarray:
        return (self.amps * np.sin(2 * math.pi * self.freqs * t + self.phases)).sum(axis=1)


def _const3(v: tuple[float, float, float]) -> Vec3Fn:
    arr = np.asarray(v, dtype=float)
    return lambda t: arr


@dataclass
class PlatformMotion:
    """Pose of the camera platform over time.

    ``position(t)`` is NED metres from home at ground level (down negative above ground),
    ``euler(t)`` is the vehicle roll/pitch/yaw before vibration, ``gimbal(t)`` the body-relative
    gimbal roll/pitch/yaw. The camera sits at the vehicle position and looks along gimbal +x.
    """

    position: Vec3Fn
    euler: Vec3Fn
    gimbal: Vec3Fn = field(default_factory=lambda: _const3((0.0, 0.0, 0.0)))
    vibration: Vibration = field(default_factory=Vibration.none)

    def vehicle_euler(self, t: float) -> np.ndarray:
        return np.asarray(self.euler(t), dtype=float) + self.vibration(t)

    def R_ned_from_body(self, t: float) -> np.ndarray:  # noqa: N802
        r, p, y = self.vehicle_euler(t)
        return euler_to_matrix(r, p, y)

    def velocity(self, t: float, h: float = 1e-3) -> np.ndarray:
        return (np.asarray(self.position(t + h)) - np.asarray(self.position(t - h))) / (2 * h)

    def body_rates(self, t: float, h: float = 1e-3) -> np.ndarray:
        """Body angular velocity (p, q, r) from the rotation between t-h and t+h."""
        dR = self.R_ned_from_body(t - h).T @ self.R_ned_from_body(t + h)  # noqa: N806
        w = np.array([dR[2, 1] - dR[1, 2], dR[0, 2] - dR[2, 0], dR[1, 0] - dR[0, 1]]) / 2.0
        s = float(np.linalg.norm(w))
        if s > 1e-12:
            ang = math.atan2(s, (np.trace(dR) - 1.0) / 2.0)
            w = w / s * ang
        return w / (2 * h)

    def attitude_at(self, t: float) -> Attitude:
        """Vehicle + gimbal attitude at time ``t`` (gimbal quaternion relative to the body)."""
        r, p, y = (float(v) for v in self.vehicle_euler(t))
        rates = self.body_rates(t)
        g = np.asarray(self.gimbal(t), dtype=float)
        return Attitude(
            timestamp=float(t),
            roll=r,
            pitch=p,
            yaw=y,
            rollspeed=float(rates[0]),
            pitchspeed=float(rates[1]),
            yawspeed=float(rates[2]),
            gimbal_q=gimbal_euler_to_quat(float(g[0]), float(g[1]), float(g[2])),
            gimbal_frame="body",
        )

    def position_at(self, t: float) -> VehiclePosition:
        ned = np.asarray(self.position(t), dtype=float)
        v = self.velocity(t)
        lat, lon, alt = ned_to_geodetic(ned)
        return VehiclePosition(
            timestamp=float(t),
            lat_deg=lat,
            lon_deg=lon,
            alt_m=alt,
            relative_alt_m=-float(ned[2]),
            vn=float(v[0]),
            ve=float(v[1]),
            vd=float(v[2]),
        )
