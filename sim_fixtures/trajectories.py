"""Smooth target and platform trajectories in NED metres, as callables of time."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.interpolate import CubicSpline

GRAVITY = np.array([0.0, 0.0, 9.81])


class Path:
    """Base class: ``p(t) -> (3,) NED``; velocity and acceleration by central differences."""

    def __call__(self, t: float) -> np.ndarray:  # pragma: no cover - abstract
        raise NotImplementedError

    def velocity(self, t: float, h: float = 1e-2) -> np.ndarray:
        return (self(t + h) - self(t - h)) / (2 * h)

    def acceleration(self, t: float, h: float = 2e-2) -> np.ndarray:
        return (self(t + h) - 2 * self(t) + self(t - h)) / (h * h)


class Static(Path):
    """A fixed point."""

    def __init__(self, p: np.ndarray) -> None:
        self.p = np.asarray(p, dtype=float)

    def __call__(self, t: float) -> np.ndarray:
        return self.p.copy()


class SplinePath(Path):
    """Cubic spline through timed waypoints (clamped to the ends outside the time range)."""

    def __init__(self, times: np.ndarray, points: np.ndarray) -> None:
        self.times = np.asarray(times, dtype=float)
        self.points = np.asarray(points, dtype=float)
        self.spline = CubicSpline(self.times, self.points, axis=0, bc_type="natural")

    @classmethod
    def constant_speed(cls, points: np.ndarray, speed: float, t0: float = 0.0) -> SplinePath:
        """Waypoints visited at roughly ``speed`` m/s (chord-length parameterisation)."""
        pts = np.asarray(points, dtype=float)
        seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
        times = t0 + np.concatenate([[0.0], np.cumsum(np.maximum(seg, 1e-3) / speed)])
        return cls(times, pts)

    def __call__(self, t: float) -> np.ndarray:
        tc = min(max(t, self.times[0]), self.times[-1])
        return np.asarray(self.spline(tc), dtype=float)


class PolarAroundPath(Path):
    """Waypoints given as (range, bearing, height offset) around a moving centre.

    Used to keep targets inside a camera's view cone: bearings and heights are chosen relative to
    where the camera looks.
    """

    def __init__(
        self, centre: Path, times: np.ndarray, rng_m: np.ndarray, bearing: np.ndarray, dheight: np.ndarray
    ) -> None:
        self.centre = centre
        self.spline = CubicSpline(
            np.asarray(times, float),
            np.stack([rng_m, np.unwrap(bearing), dheight], 1),
            axis=0,
            bc_type="natural",
        )
        self.t_end = float(times[-1])
        self.t_start = float(times[0])

    def __call__(self, t: float) -> np.ndarray:
        tc = min(max(t, self.t_start), self.t_end)
        r, b, dh = self.spline(tc)
        c = self.centre(t)
        return c + np.array([r * math.cos(b), r * math.sin(b), -dh])


class OffsetAlong(Path):
    """A path that leads another by a time offset plus a fixed NED offset (follow scenarios)."""

    def __init__(self, base: Path, dt: float, offset: np.ndarray, wobble: float = 0.0, seed: int = 0) -> None:
        self.base, self.dt, self.offset = base, dt, np.asarray(offset, float)
        r = np.random.default_rng(seed)
        self.wf = r.uniform(0.05, 0.2, 3)
        self.wp = r.uniform(0, 2 * math.pi, 3)
        self.wobble = wobble

    def __call__(self, t: float) -> np.ndarray:
        w = self.wobble * np.sin(2 * math.pi * self.wf * t + self.wp) * np.array([1.0, 1.0, 0.3])
        return self.base(t + self.dt) + self.offset + w


@dataclass
class CrashPath(Path):
    """Follows ``before`` until ``t_crash``, then falls ballistically (with drag) to the ground."""

    before: Path
    t_crash: float
    ground_z: float = 0.0

    def __call__(self, t: float) -> np.ndarray:
        if t <= self.t_crash:
            return self.before(t)
        p0 = self.before(self.t_crash)
        v0 = self.before.velocity(self.t_crash) * 0.3
        dt = t - self.t_crash
        # Fall with linear drag (terminal speed ~ 15 m/s) so the drop stays visible for a while.
        k = 9.81 / 15.0
        decay = (1 - math.exp(-k * dt)) / k
        p = p0 + v0 * decay
        p[2] = p0[2] + (9.81 / k) * (dt - decay) + v0[2] * decay
        p[2] = min(p[2], self.ground_z - 0.1)
        return p


def body_frame(vel: np.ndarray, acc: np.ndarray, kind: str, heading_hint: float = 0.0) -> np.ndarray:
    """Plausible ``R_ned_from_body`` of a flying object from its velocity and acceleration.

    ``kind="multirotor"`` tilts the thrust axis with the specific force and points the nose along the
    horizontal velocity; ``kind="fixed"`` aligns the nose with the velocity and banks into turns.
    """
    f = acc - GRAVITY  # specific force; body -z (thrust) points along it
    fn = np.linalg.norm(f)
    up = f / fn if fn > 1e-6 else np.array([0.0, 0.0, -1.0])
    vh = np.array([vel[0], vel[1], 0.0])
    if np.linalg.norm(vh) > 0.3:
        fwd = vh / np.linalg.norm(vh)
    else:
        fwd = np.array([math.cos(heading_hint), math.sin(heading_hint), 0.0])
    if kind == "fixed" and np.linalg.norm(vel) > 0.5:
        fwd = vel / np.linalg.norm(vel)
    z = -up
    x = fwd - np.dot(fwd, z) * z
    if kind == "fixed":
        x = fwd
        z = z - np.dot(z, x) * x
        if np.linalg.norm(z) < 1e-6:
            z = np.array([0.0, 0.0, 1.0])
        z = z / np.linalg.norm(z)
    else:
        x = x / max(np.linalg.norm(x), 1e-9)
    y = np.cross(z, x)
    return np.stack([x, y, z], axis=1)
