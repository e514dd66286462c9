"""Synthetic detection streams for tracker tests and the cue measurement script.

Targets are projected with the project's rotation conventions, so a camera that rotates produces
exactly the image motion the IMU homography H = K R_cur^T R_prev K^-1 predicts.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np
from scipy.optimize import linear_sum_assignment

from perception.geometry.rotations import camera_rotation, rotation_homography
from perception.types import Attitude, CameraIntrinsics, Detection, Homography, Track


@dataclass
class SynthFrame:
    """One frame of a synthetic stream: detections with their ground-truth ids."""

    timestamp: float
    attitude: Attitude
    detections: list[Detection]
    gt_ids: list[int]  # same order as detections
    gt_centres: dict[int, tuple[float, float]] = field(default_factory=dict)  # all visible targets
    homography: Homography = field(default_factory=Homography.identity)  # true prev -> cur


def project_direction(
    K: np.ndarray,
    R_ned_from_cam: np.ndarray,
    d_ned: np.ndarray,  # noqa: N803
) -> tuple[float, float] | None:
    """Pixel (project convention) where a NED direction appears; None behind the camera."""
    v = R_ned_from_cam.T @ d_ned
    if v[2] <= 1e-6:
        return None
    p = K @ (v / v[2])
    return float(p[0]), float(p[1])


def ned_direction(az: float, el: float) -> np.ndarray:
    """Unit NED vector for azimuth (from north, east positive) and elevation (up positive)."""
    return np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), -math.sin(el)])


def _box(cx: float, cy: float, size: float) -> np.ndarray:
    return np.array([cx - size / 2, cy - size / 2, cx + size / 2, cy + size / 2])


def pan_scenario(
    fps: float = 15.0,
    duration_s: float = 4.0,
    yaw_rate_deg_s: float = 20.0,
    half_period_s: float = 0.5,
    box_px: float = 8.0,
    noise_px: float = 0.5,
    seed: int = 0,
    width: int = 360,
    height: int = 360,
    hfov: float = 0.6,
) -> tuple[CameraIntrinsics, list[SynthFrame]]:
    """A target moving in azimuth while the camera yaws back and forth at ``yaw_rate_deg_s``."""
    rng = np.random.default_rng(seed)
    intr = CameraIntrinsics.from_hfov(width, height, hfov)
    K = intr.K  # noqa: N806
    rate = math.radians(yaw_rate_deg_s)
    frames: list[SynthFrame] = []
    prev_R = None  # noqa: N806
    for k in range(int(duration_s * fps)):
        t = k / fps
        # Triangle-wave yaw: constant |rate|, reversing every half period.
        n_half = math.floor(t / half_period_s)
        tau = t - n_half * half_period_s
        yaw = rate * half_period_s * (n_half % 2) + (rate * tau if n_half % 2 == 0 else -rate * tau)
        att = Attitude(timestamp=t, roll=0.0, pitch=0.0, yaw=yaw, yawspeed=rate if n_half % 2 == 0 else -rate)
        R = camera_rotation(att)  # noqa: N806
        d = ned_direction(math.radians(-3.0 + 2.0 * t), math.radians(1.5 + 0.3 * math.sin(t)))
        px = project_direction(K, R, d)
        dets, ids, centres = [], [], {}
        if px is not None:
            cx, cy = px[0] + rng.normal(0, noise_px), px[1] + rng.normal(0, noise_px)
            dets.append(Detection(_box(cx, cy, box_px), 0.9))
            ids.append(1)
            centres[1] = px
        Hm = Homography.identity() if prev_R is None else Homography(rotation_homography(K, prev_R, R), "imu")  # noqa: N806
        frames.append(SynthFrame(t, att, dets, ids, centres, Hm))
        prev_R = R  # noqa: N806
    return intr, frames


def small_target_scenario(
    n_targets: int = 8,
    num_frames: int = 300,
    fps: float = 15.0,
    size_range_px: tuple[float, float] = (3.0, 8.0),
    speed_px_s: float = 60.0,
    turn_std: float = 1.2,
    noise_px: float = 1.0,
    miss_prob: float = 0.1,
    seed: int = 0,
    width: int = 360,
    height: int = 360,
) -> list[SynthFrame]:
    """Static camera, small manoeuvring targets (random turns), jittery and missed detections."""
    rng = np.random.default_rng(seed)
    pos = rng.uniform([40, 40], [width - 40, height - 40], size=(n_targets, 2))
    heading = rng.uniform(0, 2 * math.pi, n_targets)
    speed = rng.uniform(0.5, 1.5, n_targets) * speed_px_s
    size = rng.uniform(*size_range_px, n_targets)
    dt = 1.0 / fps
    frames: list[SynthFrame] = []
    for k in range(num_frames):
        heading += rng.normal(0, turn_std * math.sqrt(dt), n_targets)
        pos += dt * speed[:, None] * np.stack([np.cos(heading), np.sin(heading)], 1)
        # Bounce off the borders so targets stay in view.
        for ax, lim in ((0, width), (1, height)):
            lo, hi = pos[:, ax] < 10, pos[:, ax] > lim - 10
            if ax == 0:
                heading[lo | hi] = math.pi - heading[lo | hi]
            else:
                heading[lo | hi] = -heading[lo | hi]
            pos[:, ax] = np.clip(pos[:, ax], 10, lim - 10)
        dets, ids, centres = [], [], {}
        for i in range(n_targets):
            centres[i + 1] = (float(pos[i, 0]), float(pos[i, 1]))
            if rng.random() < miss_prob:
                continue
            c = pos[i] + rng.normal(0, noise_px, 2)
            s = size[i] * rng.uniform(0.8, 1.2)
            dets.append(Detection(_box(c[0], c[1], s), float(rng.uniform(0.55, 0.95))))
            ids.append(i + 1)
        att = Attitude(timestamp=k * dt, roll=0.0, pitch=0.0, yaw=0.0)
        frames.append(SynthFrame(k * dt, att, dets, ids, centres))
    return frames


@dataclass
class IdStats:
    """Identity metrics of one run (CLEAR-MOT style ID switches)."""

    id_switches: int
    distinct_ids: int
    matched: int
    gt_total: int


def count_id_switches(frames: list[SynthFrame], outputs: list[list[Track]], gate_px: float = 10.0) -> IdStats:
    """Match tracks to ground truth by centre distance per frame and count identity changes."""
    last: dict[int, int] = {}
    switches = matched = total = 0
    seen: set[int] = set()
    for f, tracks in zip(frames, outputs, strict=True):
        gids = list(f.gt_centres)
        total += len(gids)
        if not gids or not tracks:
            continue
        g = np.array([f.gt_centres[i] for i in gids])
        c = np.array([t.center for t in tracks])
        d = np.linalg.norm(g[:, None] - c[None], axis=2)
        rows, cols = linear_sum_assignment(np.where(d <= gate_px, d, 1e6))
        for r, k in zip(rows, cols, strict=True):
            if d[r, k] > gate_px:
                continue
            gid, tid = gids[r], tracks[k].track_id
            matched += 1
            seen.add(tid)
            if gid in last and last[gid] != tid:
                switches += 1
            last[gid] = tid
    return IdStats(switches, len(seen), matched, total)
