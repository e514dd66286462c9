"""Pieces the scenario builder composes: background, trees and buildings, target paths, camera aims.

Each draws from the generator it is given, in a fixed order, so a (scenario, seed) renders the same
frames every time.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Callable

import numpy as np

from perception.geometry.rotations import euler_to_matrix, matrix_to_euler
from sim_fixtures.background import Background, GroundParams, SkyParams
from sim_fixtures.raster import OCCLUDER_ID, Lighting
from sim_fixtures.shapes import building_prims, tree_prims
from sim_fixtures.trajectories import Path, PolarAroundPath, SplinePath


def rng_for(name: str, seed: int) -> np.random.Generator:
    """The scenario's generator: seeded by its name and the seed, so scenarios never share draws."""
    return np.random.default_rng([zlib.crc32(name.encode()), int(seed) & 0xFFFFFFFF])


def make_background(
    rng: np.random.Generator, ground: bool = True, cloud_cover: float | None = None, pano_width: int = 2048
) -> tuple[Background, Lighting]:
    """Random sky/ground appearance and the matching lighting."""
    sun_az = float(rng.uniform(0, 2 * math.pi))
    sun_el = float(rng.uniform(0.25, 1.1))
    zen = np.array([rng.uniform(160, 215), rng.uniform(95, 150), rng.uniform(30, 80)])
    hor = np.array([rng.uniform(220, 245), rng.uniform(205, 235), rng.uniform(185, 225)])
    cover = float(rng.uniform(0.35, 0.85)) if cloud_cover is None else cloud_cover
    sky = SkyParams(
        seed=int(rng.integers(0, 2**31)),
        sun_az=sun_az,
        sun_el=sun_el,
        cloud_cover=cover,
        zenith_bgr=tuple(zen.tolist()),
        horizon_bgr=tuple(hor.tolist()),
        cloud_drift_rad_s=float(rng.uniform(0.0005, 0.002)),
        width=pano_width,
    )
    gp = GroundParams(seed=int(rng.integers(0, 2**31)), palette=int(rng.integers(0, 3))) if ground else None
    vis = float(rng.uniform(3500, 9000))
    bg = Background(sky, gp, hor.astype(np.float32), visibility_m=vis)
    sun = np.array(
        [math.cos(sun_el) * math.cos(sun_az), math.cos(sun_el) * math.sin(sun_az), -math.sin(sun_el)]
    )
    return bg, Lighting(sun=sun, haze_bgr=hor.astype(np.float32), visibility_m=vis, ir_visibility_m=vis * 1.5)


def scatter_trees(
    rng: np.random.Generator,
    centre: np.ndarray,
    n: int,
    r_min: float,
    r_max: float,
    bearing: float | None = None,
    spread: float = math.pi,
    h_range=(5.0, 14.0),
    first_id: int = 0,
) -> list:
    """``n`` trees on the ground between ``r_min`` and ``r_max`` from ``centre`` (optionally in a sector)."""
    prims = []
    for k in range(n):
        r = float(np.sqrt(rng.uniform(r_min**2, r_max**2)))
        b = (
            float(rng.uniform(-math.pi, math.pi))
            if bearing is None
            else bearing + float(rng.uniform(-spread, spread))
        )
        base = centre + np.array([r * math.cos(b), r * math.sin(b), 0.0])
        base[2] = 0.0
        prims += tree_prims(base, float(rng.uniform(*h_range)), rng, OCCLUDER_ID + first_id + k)
    return prims


def scatter_buildings(
    rng: np.random.Generator,
    centre: np.ndarray,
    n: int,
    r_min: float,
    r_max: float,
    first_id: int = 3000,
    h_max: float = 18.0,
) -> list:
    """``n`` box buildings between ``r_min`` and ``r_max`` from ``centre``, at most ``h_max`` tall."""
    prims = []
    for k in range(n):
        r = float(rng.uniform(r_min, r_max))
        b = float(rng.uniform(-math.pi, math.pi))
        base = centre + np.array([r * math.cos(b), r * math.sin(b), 0.0])
        size = (float(rng.uniform(8, 25)), float(rng.uniform(8, 25)), float(rng.uniform(4, max(4.5, h_max))))
        prims += building_prims(base, size, float(rng.uniform(0, math.pi)), rng, OCCLUDER_ID + first_id + k)
    return prims


def polar_path(
    rng: np.random.Generator,
    centre: Path,
    duration: float,
    yaw0: float,
    bearing_half: float,
    r_min: float,
    r_max: float,
    dh_max: float,
    cam_h_half: float,
    leg_s: float = 5.0,
    bearing_bias: float = 0.0,
    min_height: float | None = None,
) -> PolarAroundPath:
    """Random smooth path around ``centre`` inside a bearing sector and a range/height band."""
    n = max(3, int(math.ceil(duration / leg_s)) + 2)
    times = np.linspace(-leg_s, duration + leg_s, n)
    rr = rng.uniform(r_min, r_max, n)
    bb = yaw0 + bearing_bias + rng.uniform(-bearing_half, bearing_half, n)
    lim = np.minimum(dh_max, rr * math.tan(cam_h_half))
    dh = rng.uniform(-1, 1, n) * lim
    if dh_max <= 0:
        dh = rng.uniform(-0.3, 0.3, n)
    if min_height is not None:  # stay above the ground (heights are relative to the camera)
        dh = np.maximum(dh, min_height)
    return PolarAroundPath(centre, times, rr, bb, dh)


def follow_euler(pos: Callable, aim: Callable, lag: float = 0.25, yaw_osc: tuple[float, float] = (0.0, 1.0)):
    """Vehicle yaw towards ``aim`` (with lag), tilt from the vehicle's own acceleration."""

    def euler(t: float) -> np.ndarray:
        p = pos(t)
        q = aim(t - lag)
        d = q - p
        yaw = math.atan2(d[1], d[0]) + yaw_osc[0] * math.sin(2 * math.pi * t / yaw_osc[1])
        v = (pos(t + 0.05) - pos(t - 0.05)) / 0.1
        a = (pos(t + 0.1) - 2 * p + pos(t - 0.1)) / 0.01
        cy, sy = math.cos(yaw), math.sin(yaw)
        fwd_a = a[0] * cy + a[1] * sy
        lat_a = -a[0] * sy + a[1] * cy
        fwd_v = v[0] * cy + v[1] * sy
        pitch = -math.atan2(fwd_a, 9.81) - 0.012 * fwd_v
        roll = math.atan2(lat_a, 9.81)
        return np.array([roll, pitch, yaw])

    return euler


def stabilised_gimbal(
    euler: Callable,
    aim: Callable | None,
    pos: Callable,
    pitch_bias: float = 0.0,
    lag: float = 0.25,
    extra: Callable | None = None,
):
    """Body-relative gimbal angles that hold the camera level (and pitched at ``aim``)."""

    def gimbal(t: float) -> np.ndarray:
        r, p, y = euler(t)
        Rb = euler_to_matrix(r, p, y)  # noqa: N806
        g_pitch = pitch_bias
        g_yaw = 0.0
        if aim is not None:
            d = aim(t - lag) - pos(t)
            g_pitch += math.atan2(-d[2], math.hypot(d[0], d[1]))
        if extra is not None:
            dp, dyaw = extra(t)
            g_pitch += dp
            g_yaw += dyaw
        Rd = euler_to_matrix(0.0, g_pitch, y + g_yaw)  # noqa: N806
        return np.array(matrix_to_euler(Rb.T @ Rd))

    return gimbal


def loop_path(
    rng: np.random.Generator,
    start: np.ndarray,
    length: float,
    step: float,
    turn_sd: float,
    sharp: bool = False,
) -> SplinePath:
    """Waypoints of a wandering (or, ``sharp``, sharply turning) ground track ``length`` m long."""
    pts = [start.copy()]
    heading = float(rng.uniform(0, 2 * math.pi))
    dist = 0.0
    while dist < length:
        if sharp:
            heading += float(rng.choice([-1, 1])) * float(rng.uniform(1.2, 1.9))
            seg = float(rng.uniform(25, 45))
            # Points just before and after the corner make a tight turn radius.
            p = pts[-1]
            pts.append(p + seg * np.array([math.cos(heading), math.sin(heading), 0.0]) * 0.08)
            pts.append(p + seg * np.array([math.cos(heading), math.sin(heading), 0.0]))
        else:
            heading += float(rng.normal(0, turn_sd))
            seg = step
            pts.append(pts[-1] + seg * np.array([math.cos(heading), math.sin(heading), 0.0]))
        dist += seg
    return np.array(pts)


def crossing_path(
    home: np.ndarray,
    yaw0: float,
    dist: float,
    speed: float,
    dur: float,
    rng: np.random.Generator,
    height: float,
    hfov: float,
) -> SplinePath:
    """A straight pass across the view at ``dist`` metres, ``height`` above the camera."""
    b0 = yaw0 + float(rng.uniform(-0.15, 0.15))
    c = home + dist * np.array([math.cos(b0), math.sin(b0), 0.0]) + np.array([0.0, 0.0, -height])
    dirv = np.array([-math.sin(b0), math.cos(b0), 0.0]) * (1 if rng.random() < 0.5 else -1)
    half = speed * dur / 2
    pts = np.stack([c - dirv * (half + speed * 5), c, c + dirv * (half + speed * 5)])
    return SplinePath(np.array([-5.0, dur / 2, dur + 5.0]), pts)
