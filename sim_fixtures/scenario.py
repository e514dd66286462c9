"""Scenarios: a world, a camera platform and targets over time, rendered lazily frame by frame.

>>> sc = get_scenario("M2", seed=0, width=360, height=360, hfov=0.6)
>>> for f in sc.frames(modalities=("rgb",)):
...     f.images["rgb"], f.gt, f.attitude
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from perception.geometry.rotations import camera_rotation, rotation_homography
from perception.types import Attitude, CameraIntrinsics, GTObject, VehiclePosition
from sim_fixtures import suite
from sim_fixtures.raster import Camera
from sim_fixtures.sensor import (
    AttitudeErrors,
    Degradations,
    ThermalSensor,
    add_noise,
    exposure,
    jpeg,
    motion_blur,
    pseudo_ir,
)
from sim_fixtures.spec import ScenarioSpec

MODALITIES = ("rgb", "thermal", "pseudo_ir")


@dataclass
class SimFrame:
    """One rendered frame with its ground truth and the pose it was rendered from."""

    index: int
    timestamp: float
    images: dict[str, np.ndarray]
    gt: list[GTObject]
    attitude: Attitude
    position: VehiclePosition


class Scenario:
    """A renderable scenario; frames are produced lazily and deterministically from the seed."""

    def __init__(self, spec: ScenarioSpec, seed: int, width: int, height: int, hfov: float) -> None:
        self.spec = spec
        self.seed = int(seed)
        self.name = spec.name
        self.description = spec.description
        self.fps = float(spec.fps)
        self.duration_s = float(spec.duration_s)
        self.num_frames = int(round(self.duration_s * self.fps))
        self.hfov = float(hfov)
        self.intrinsics = CameraIntrinsics.from_hfov(width, height, hfov)
        self.degradations = spec.degradations
        self.attitude_errors = AttitudeErrors()
        self._att_cache: dict[float, Attitude] = {}
        d = spec.degradations
        self._thermal = ThermalSensor(
            width, height, seed=self.seed, noise=d.thermal_noise, blur=d.thermal_blur, fpn=d.thermal_fpn
        )

    # --- pose -----------------------------------------------------------------------------------
    def attitude_at(self, t: float) -> Attitude:
        """Vehicle + gimbal attitude at ``t`` seconds from the scenario start (exact, analytic)."""
        t = float(t)
        a = self._att_cache.get(t)
        if a is None:
            if len(self._att_cache) > 256:
                self._att_cache.clear()
            a = self._att_cache[t] = self.spec.platform.attitude_at(t)
        return a

    def reported_attitude(self, t: float) -> Attitude:
        """The attitude handed to the pipeline with the frame at ``t``: :meth:`attitude_at` with
        :attr:`attitude_errors` applied (stamped with the frame time, as an aligned stream would be)."""
        e = self.attitude_errors
        if e.exact:
            return self.attitude_at(t)
        ts = max(float(t) - e.latency_s, 0.0)
        k = int(round(ts * self.fps))
        if e.rate_hz > 0:
            k = int(math.floor(ts * e.rate_hz + 1e-9))
            ts = k / e.rate_hz
        a = self.attitude_at(ts)
        if e.noise_deg > 0:  # deterministic per sample, like the image noise per frame
            n = np.radians(e.noise_deg) * np.random.default_rng([self.seed, k, 11]).standard_normal(3)
            a = dataclasses.replace(a, roll=a.roll + n[0], pitch=a.pitch + n[1], yaw=a.yaw + n[2])
        return dataclasses.replace(a, timestamp=float(t))

    def position_at(self, t: float) -> VehiclePosition:
        """Vehicle position (WGS84, AMSL) and NED velocity at ``t``."""
        return self.spec.platform.position_at(float(t))

    def camera_at(self, t: float) -> Camera:
        """The camera (intrinsics, R_ned_from_cam, NED position) at ``t``."""
        R = camera_rotation(self.attitude_at(t))  # noqa: N806
        i = self.intrinsics
        return Camera(i.K, R, np.asarray(self.spec.platform.position(t), float), i.width, i.height)

    def homography(self, t_prev: float, t_cur: float) -> np.ndarray:
        """Pure-rotation homography between two instants, pixel-corner convention."""
        return rotation_homography(
            self.intrinsics.K,
            camera_rotation(self.attitude_at(t_prev)),
            camera_rotation(self.attitude_at(t_cur)),
        )

    def telemetry(self, rate_hz: float = 50.0) -> list[tuple[Attitude, VehiclePosition]]:
        """(Attitude, VehiclePosition) at t = k / rate_hz over the scenario."""
        if not (math.isfinite(rate_hz) and rate_hz > 0):
            raise ValueError(f"telemetry rate must be > 0 Hz, got {rate_hz}")
        n = int(math.floor(self.duration_s * rate_hz + 1e-9)) + 1
        return [(self.attitude_at(k / rate_hz), self.position_at(k / rate_hz)) for k in range(n)]

    # --- frames -----------------------------------------------------------------------------------
    def frames(
        self, modalities: Sequence[str] = ("rgb",), start: int = 0, stop: int | None = None
    ) -> Iterator[SimFrame]:
        """Render frames ``start`` .. ``stop`` (exclusive) with only the requested modalities."""
        mods = tuple(modalities)
        for m in mods:
            if m not in MODALITIES:
                raise ValueError(f"unknown modality {m!r}; choose from {', '.join(MODALITIES)}")
        stop = self.num_frames if stop is None else min(stop, self.num_frames)
        for i in range(start, stop):
            yield self.render_frame(i, mods)

    def render_frame(self, index: int, modalities: Sequence[str] = ("rgb",)) -> SimFrame:
        """Render one frame (deterministic: depends only on the seed and the index)."""
        t = index / self.fps
        cam = self.camera_at(t)
        buf, ids, gt = self.spec.scene.render(cam, t, index)
        d = self.degradations
        if d.rolling_shutter_s > 0:
            buf, ids, gt = self._rolling_shutter(buf, ids, gt, t)
        rng = np.random.default_rng([self.seed, index, 7])
        blur_dxy = self._blur_vector(t) if d.motion_blur_s > 0 else (0.0, 0.0)
        images: dict[str, np.ndarray] = {}
        rgb = None
        if "rgb" in modalities or "pseudo_ir" in modalities:
            rgb = cv2.cvtColor(buf, cv2.COLOR_BGRA2BGR)
            rgb = motion_blur(rgb, *blur_dxy)
            if d.exposure_amp > 0:
                rgb = exposure(
                    rgb, 1.0 + d.exposure_amp * math.sin(2 * math.pi * t / d.exposure_period_s + self.seed)
                )
            rgb = add_noise(rgb, d.noise_sigma, rng)
            rgb = jpeg(rgb, d.jpeg_quality)
        if "rgb" in modalities:
            images["rgb"] = rgb
        if "pseudo_ir" in modalities:
            images["pseudo_ir"] = pseudo_ir(rgb)
        if "thermal" in modalities:
            tch = motion_blur(cv2.extractChannel(buf, 3), *blur_dxy)
            images["thermal"] = self._thermal.render(tch, rng, smooth_agc=False)
        return SimFrame(index, t, images, gt, self.reported_attitude(t), self.position_at(t))

    def _rolling_shutter(self, buf: np.ndarray, ids: np.ndarray, gt: list[GTObject], t: float):
        """Rows read out over ``rolling_shutter_s``: row y sees the scene with the attitude at its read time.

        The global-shutter frame (attitude at ``t``, the middle row) is resampled per row through
        H_y = K R(t)^T R(t_y) K^-1 (rotation only); boxes are recomputed from the warped id buffer.
        """
        Hh, Ww = ids.shape  # noqa: N806
        ro = self.degradations.rolling_shutter_s
        K = self.intrinsics.K  # noqa: N806
        Kinv = np.linalg.inv(K)  # noqa: N806
        R_mid = camera_rotation(self.attitude_at(t))  # noqa: N806
        # Rotation at a few instants across the read-out, interpolated per row (small angles).
        ts = np.linspace(-0.5, 0.5, 5) * ro
        rvecs = np.array(
            [cv2.Rodrigues(R_mid.T @ camera_rotation(self.attitude_at(t + dt)))[0].ravel() for dt in ts]
        )
        row_dt = ((np.arange(Hh) + 0.5) / Hh - 0.5) * ro
        rv = np.stack([np.interp(row_dt, ts, rvecs[:, k]) for k in range(3)], 1)
        Hs = []  # noqa: N806
        for r in rv:
            Hs.append(K @ cv2.Rodrigues(r)[0] @ Kinv)
        Hs = np.array(Hs)  # noqa: N806
        xs = np.arange(Ww) + 0.5
        p = np.stack(np.broadcast_arrays(xs[None, :], (np.arange(Hh) + 0.5)[:, None], np.ones((1, 1))), -1)
        q = np.einsum("yij,yxj->yxi", Hs, p)
        mx = (q[..., 0] / q[..., 2] - 0.5).astype(np.float32)
        my = (q[..., 1] / q[..., 2] - 0.5).astype(np.float32)
        out = cv2.remap(buf, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE)
        ids2 = cv2.remap(ids, mx, my, cv2.INTER_NEAREST, borderMode=cv2.BORDER_CONSTANT, borderValue=0)
        new_gt = []
        for g in gt:
            ys, xs_ = np.nonzero(ids2 == g.track_id)
            if len(xs_) == 0:
                continue
            box = (float(xs_.min()), float(ys.min()), float(xs_.max() + 1), float(ys.max() + 1))
            new_gt.append(GTObject(g.frame, g.track_id, g.class_name, box, g.distance_m, g.visibility))
        return out, ids2, new_gt

    def _blur_vector(self, t: float) -> tuple[float, float]:
        e = self.degradations.motion_blur_s
        H = self.homography(t - e / 2, t + e / 2)  # noqa: N806
        c = np.array([self.intrinsics.cx, self.intrinsics.cy, 1.0])
        q = H @ c
        return float(q[0] / q[2] - c[0]), float(q[1] / q[2] - c[1])

    def meta(self) -> dict:
        """JSON-serialisable description of the scenario."""
        i = self.intrinsics
        return {
            "name": self.name,
            "description": self.description,
            "seed": self.seed,
            "fps": self.fps,
            "num_frames": self.num_frames,
            "duration_s": self.duration_s,
            "width": i.width,
            "height": i.height,
            "hfov": self.hfov,
            "fx": i.fx,
            "fy": i.fy,
            "cx": i.cx,
            "cy": i.cy,
            **self.spec.meta,
        }


# The names come from the scenario table (sim_fixtures/scenarios.yaml): the accuracy suite follows the
# thesis's table 3.3; the replays (camera attitude from real SITL logs) feed the ego-motion ablation.
SUITE_DEFAULT: list[str] = [n for n, e in suite.scenario_table().items() if e.suite == "accuracy"]
REPLAY_SCENARIOS: list[str] = [n for n, e in suite.scenario_table().items() if e.suite == "replay"]
ALL_SCENARIOS: list[str] = list(suite.scenario_table())  # every name get_scenario accepts


def get_scenario(
    name: str,
    seed: int = 0,
    width: int = 360,
    height: int = 360,
    hfov: float = 0.6,
    duration_s: float | None = None,
    degradations: Degradations | None = None,
    fps: float | None = None,
) -> Scenario:
    """Build a named scenario of the suite (see ``SUITE_DEFAULT``); raises ``ValueError`` on bad args."""
    key = str(name).upper()
    if key not in ALL_SCENARIOS:
        raise ValueError(f"unknown scenario {name!r}; choose from {', '.join(ALL_SCENARIOS)}")
    if (
        not (isinstance(width, int) and isinstance(height, int))
        or width < 16
        or height < 16
        or width > 8192
        or height > 8192
    ):
        raise ValueError(f"image size must be integers in 16..8192, got {width}x{height}")
    if not (math.isfinite(hfov) and 0.02 < hfov < 3.0):
        raise ValueError(f"hfov must be in (0.02, 3.0) rad, got {hfov}")
    if duration_s is not None and not (math.isfinite(duration_s) and 0 < duration_s <= 3600):
        raise ValueError(f"duration must be in (0, 3600] s, got {duration_s}")
    if degradations is not None:
        degradations.validate()
    if fps is not None and not (math.isfinite(fps) and 0 < fps <= 1000):
        raise ValueError(f"fps must be in (0, 1000], got {fps}")
    spec = suite.build(key, seed=int(seed), width=width, height=height, hfov=hfov, duration_s=duration_s)
    if fps is not None:  # a slower camera (or a pipeline that keeps only every k-th frame)
        spec.fps = float(fps)
    if degradations is not None:
        spec.degradations = degradations
    return Scenario(spec, seed, width, height, hfov)


def describe_table() -> list[dict[str, str]]:
    """One row per scenario of the table: name, suite, camera motion, targets, thesis row, description."""
    rows = []
    for name, e in suite.scenario_table().items():
        counts: dict[str, int] = {}
        for g in e.targets:
            counts[g.cls] = counts.get(g.cls, 0) + (2 if g.path.kind == "crash_pair" else g.count)
        rows.append(
            {
                "name": name,
                "suite": e.suite,
                "camera": e.camera.motion,
                "targets": ", ".join(f"{n} {c}" for c, n in counts.items()),
                "thesis": e.thesis or "-",
                "description": e.description,
            }
        )
    return rows


def describe_suite() -> list[tuple[str, str]]:
    """(name, description) of every suite scenario."""
    return [(n, suite.scenario_table()[n].description) for n in ALL_SCENARIOS]
