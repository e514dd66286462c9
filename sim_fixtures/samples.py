"""Random single-frame training samples (paired RGB / thermal / pseudo-IR with boxes) for detector and
classifier training.

>>> rng = np.random.default_rng(0)
>>> s = random_training_sample(rng, width=320, height=256)
>>> s.images["rgb"], s.images["thermal"], s.images["pseudo_ir"], s.gt
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from perception.geometry.rotations import R_GIMBAL_FROM_CAM, euler_to_matrix
from perception.types import CLASS_NAMES, CameraIntrinsics, GTObject
from sim_fixtures.background import Background, GroundParams, SkyParams
from sim_fixtures.raster import OCCLUDER_ID, Camera, Lighting
from sim_fixtures.render import Scene, Target
from sim_fixtures.sensor import ThermalSensor, add_noise, exposure, jpeg, motion_blur, pseudo_ir
from sim_fixtures.shapes import TargetModel, building_prims, tree_prims
from sim_fixtures.trajectories import Path

SKY_POOL = 8  # distinct cached sky panoramas; colour, sun and view direction vary per sample
GROUND_POOL = 3


@dataclass
class TrainingSample:
    """One random frame: images by modality, visible-extent boxes, and how it was made."""

    images: dict[str, np.ndarray]
    gt: list[GTObject]
    intrinsics: CameraIntrinsics
    meta: dict = field(default_factory=dict)


class LinearPath(Path):
    """Constant-velocity motion through ``p0`` at t = 0."""

    def __init__(self, p0: np.ndarray, v: np.ndarray) -> None:
        self.p0, self.v = np.asarray(p0, float), np.asarray(v, float)

    def __call__(self, t: float) -> np.ndarray:
        return self.p0 + self.v * t

    def velocity(self, t: float, h: float = 1e-2) -> np.ndarray:
        return self.v.copy()

    def acceleration(self, t: float, h: float = 2e-2) -> np.ndarray:
        return np.zeros(3)


@functools.lru_cache(maxsize=SKY_POOL)
def _sky(k: int) -> SkyParams:
    r = np.random.default_rng([777, k])
    return SkyParams(
        seed=1000 + k,
        sun_az=float(r.uniform(0, 2 * math.pi)),
        sun_el=float(r.uniform(0.2, 1.1)),
        cloud_cover=float([0.05, 0.3, 0.5, 0.7, 0.9, 0.4, 0.6, 0.2][k % 8]),
        zenith_bgr=(float(r.uniform(150, 215)), float(r.uniform(95, 150)), float(r.uniform(30, 90))),
        horizon_bgr=(float(r.uniform(215, 245)), float(r.uniform(200, 235)), float(r.uniform(180, 230))),
        width=2048,
    )


@functools.lru_cache(maxsize=SKY_POOL * (GROUND_POOL + 1) * 3)
def _background(k_sky: int, k_ground: int, vis_bin: int) -> tuple[Background, Lighting]:
    sp = _sky(k_sky)
    gp = GroundParams(seed=500 + k_ground, palette=k_ground) if k_ground >= 0 else None
    haze = np.array(sp.horizon_bgr, np.float32)
    vis = [2500.0, 5000.0, 9000.0][vis_bin]
    bg = Background(sp, gp, haze, visibility_m=vis)
    sun = np.array(
        [
            math.cos(sp.sun_el) * math.cos(sp.sun_az),
            math.cos(sp.sun_el) * math.sin(sp.sun_az),
            -math.sin(sp.sun_el),
        ]
    )
    return bg, Lighting(sun=sun, haze_bgr=haze, visibility_m=vis, ir_visibility_m=vis * 1.5)


@functools.lru_cache(maxsize=8)
def _thermal(width: int, height: int) -> ThermalSensor:
    return ThermalSensor(width, height, seed=99, noise=2.0, blur=0.7, fpn=2.5)


def _random_size_px(rng: np.random.Generator) -> float:
    """Apparent size: log-uniform over 2..120 px (as many tiny targets as large ones)."""
    return float(math.exp(rng.uniform(math.log(2.0), math.log(120.0))))


def random_training_sample(
    rng: np.random.Generator,
    width: int = 320,
    height: int = 256,
    max_targets: int = 5,
    classes: tuple[str, ...] = CLASS_NAMES,
    modalities: tuple[str, ...] = ("rgb", "thermal", "pseudo_ir"),
) -> TrainingSample:
    """Random sky/ground/occluders, 0..``max_targets`` targets of ``classes``, random degradations.

    Deterministic for a given generator state. Targets are placed by choosing an image position and
    an apparent size (2..120 px), then the distance that gives that size for the object's metric size.
    """
    if width < 16 or height < 16:
        raise ValueError(f"sample size must be at least 16x16, got {width}x{height}")
    for c in classes:
        if c not in CLASS_NAMES:
            raise ValueError(f"unknown class {c!r}; choose from {', '.join(CLASS_NAMES)}")
    hfov = round(float(rng.uniform(0.3, 1.2)) / 0.02) * 0.02  # quantised so pixel rays can be cached
    intr = CameraIntrinsics.from_hfov(width, height, hfov)
    alt = float(math.exp(rng.uniform(math.log(3.0), math.log(400.0))))
    ground = rng.random() < 0.85
    bg, light = _background(
        int(rng.integers(0, SKY_POOL)),
        int(rng.integers(0, GROUND_POOL)) if ground else -1,
        int(rng.integers(0, 3)),
    )
    yaw = float(rng.uniform(-math.pi, math.pi))
    pitch = float(rng.uniform(-0.35, 0.55))
    roll = float(rng.normal(0, 0.12))
    R_body = euler_to_matrix(roll, pitch, yaw)  # noqa: N806
    R = R_body @ R_GIMBAL_FROM_CAM  # noqa: N806
    C = np.array([0.0, 0.0, -alt]) + np.array([rng.uniform(-300, 300), rng.uniform(-300, 300), 0.0])  # noqa: N806
    cam = Camera(intr.K, R, C, width, height)
    occluders = []
    if ground and alt < 60 and rng.random() < 0.6:
        for k in range(int(rng.integers(2, 25))):
            r = float(rng.uniform(10, 300))
            b = yaw + float(rng.uniform(-hfov, hfov))
            base = np.array([C[0] + r * math.cos(b), C[1] + r * math.sin(b), 0.0])
            if rng.random() < 0.8:
                occluders += tree_prims(base, float(rng.uniform(4, 16)), rng, OCCLUDER_ID + k)
            else:
                occluders += building_prims(
                    base,
                    (float(rng.uniform(6, 25)), float(rng.uniform(6, 25)), float(rng.uniform(4, 20))),
                    float(rng.uniform(0, 3)),
                    rng,
                    OCCLUDER_ID + k,
                )
    targets = []
    n_t = int(rng.integers(0, max_targets + 1))
    t_anim = float(rng.uniform(0, 100))
    Kinv = np.linalg.inv(intr.K)  # noqa: N806
    for k in range(n_t):
        cls = classes[int(rng.integers(0, len(classes)))]
        model = TargetModel.random(cls, rng)
        size_px = _random_size_px(rng)
        if cls == "airplane" and rng.random() < 0.5:
            size_px = min(size_px, 15.0)
        u, v = rng.uniform(-0.02, 1.02) * width, rng.uniform(-0.02, 1.02) * height
        ray = R @ (Kinv @ np.array([u, v, 1.0]))
        ray /= np.linalg.norm(ray)
        dist = model.size_m * intr.fx / size_px
        if ray[2] > 1e-3 and ground:
            dist = min(dist, 0.9 * (alt - 0.5) / ray[2])  # stay above the ground
        dist = max(dist, 2.0 * model.size_m + 1.0)
        p = C + ray * dist
        speed = {"drone": 8.0, "bird": 9.0, "airplane": 60.0, "helicopter": 35.0}[cls]
        hd = float(rng.uniform(-math.pi, math.pi))
        vel = (
            speed * float(rng.uniform(0.2, 1.0)) * np.array([math.cos(hd), math.sin(hd), rng.normal(0, 0.1)])
        )
        if cls == "drone" and model.variant != 3 and rng.random() < 0.3:
            vel = vel * 0.05  # hovering
        targets.append(Target(k + 1, model, LinearPath(p - vel * t_anim, vel)))
    scene = Scene(bg, light, occluders, targets)
    buf, _ids, gt = scene.render(cam, t_anim, 0)
    images: dict[str, np.ndarray] = {}
    blur = (float(rng.normal(0, 3)), float(rng.normal(0, 1.5))) if rng.random() < 0.3 else (0.0, 0.0)
    noise = float(rng.uniform(0.5, 4.0))
    q = int(rng.integers(35, 95)) if rng.random() < 0.35 else 0
    gain = float(rng.uniform(0.75, 1.25)) if rng.random() < 0.4 else 1.0
    rgb = motion_blur(cv2.cvtColor(buf, cv2.COLOR_BGRA2BGR), *blur)
    rgb = jpeg(add_noise(exposure(rgb, gain), noise, rng), q)
    if "rgb" in modalities:
        images["rgb"] = rgb
    if "pseudo_ir" in modalities:
        images["pseudo_ir"] = pseudo_ir(rgb)
    if "thermal" in modalities:
        th = _thermal(width, height).render(
            motion_blur(cv2.extractChannel(buf, 3), *blur), rng, smooth_agc=False
        )
        images["thermal"] = jpeg(th, q)
    meta = {
        "hfov": hfov,
        "alt_m": alt,
        "roll": roll,
        "pitch": pitch,
        "yaw": yaw,
        "noise": noise,
        "jpeg": q,
        "blur": blur,
        "gain": gain,
        "ground": ground,
    }
    return TrainingSample(images, gt, intr, meta)
