"""Crop caches of simulator targets for the simulated camera's encoder (``training.sim_encoder_train``).

Two sources, both cut with the runtime's crop function (``perception.classification.crops``):

- the suite's scenarios rendered with chosen seeds (tuning seeds only: the held-out ones must stay
  unseen), every ``step``-th frame; the mixed-class scenarios, whose airplanes and helicopter are the
  rare classes, for their full length;
- random single-frame samples (``sim_fixtures.samples.random_training_sample``): every class alike,
  2-120 px, random skies, grounds, cameras and degradations.

Each part is saved on its own (``<cache>/<part>.npz``), so an interrupted build resumes where it
stopped. Training crops are cut around a jittered box (the tracker's boxes are not the ground truth's
to the pixel); calibration crops around the ground-truth box.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from perception.classification.crops import square_crop
from perception.types import CLASS_NAMES

log = logging.getLogger(__name__)

MIN_BOX_PX = 3.0


@dataclass(frozen=True)
class CropParams:
    """How crops are cut (the runtime's classifier settings) and jittered."""

    size: int = 96
    padding: float = 1.5
    min_crop_px: float = 32.0
    jitter_shift: float = 0.0  # centre shift, fraction of the longer box side (std)
    jitter_scale: float = 0.0  # log-scale of the box (std)


def jitter_box(box, rng: np.random.Generator, shift: float, scale: float) -> tuple[float, ...]:
    """``box`` (xyxy) moved by ``shift`` x its longer side and scaled by ``exp(N(0, scale))`` (std)."""
    x1, y1, x2, y2 = (float(v) for v in box[:4])
    if shift <= 0 and scale <= 0:
        return x1, y1, x2, y2
    side = max(x2 - x1, y2 - y1, 1.0)
    cx = (x1 + x2) / 2 + rng.normal(0, shift) * side
    cy = (y1 + y2) / 2 + rng.normal(0, shift) * side
    k = float(np.exp(rng.normal(0, scale)))
    hw, hh = (x2 - x1) * k / 2, (y2 - y1) * k / 2
    return cx - hw, cy - hh, cx + hw, cy + hh


class _Crops:
    def __init__(self, params: CropParams, rng: np.random.Generator) -> None:
        self.p, self.rng = params, rng
        self.rgb: list[np.ndarray] = []
        self.thermal: list[np.ndarray] = []
        self.labels: list[int] = []
        self.size_px: list[float] = []

    def add(self, rgb: np.ndarray, thermal: np.ndarray, gt) -> None:
        th = thermal if thermal.ndim == 3 else np.repeat(thermal[..., None], 3, axis=2)
        for g in gt:
            x1, y1, x2, y2 = g.box
            if g.class_name not in CLASS_NAMES or max(x2 - x1, y2 - y1) < MIN_BOX_PX:
                continue
            p = self.p
            box = jitter_box(g.box, self.rng, p.jitter_shift, p.jitter_scale)
            self.rgb.append(square_crop(rgb, box, p.size, p.padding, p.min_crop_px))
            self.thermal.append(square_crop(th, box, p.size, p.padding, p.min_crop_px)[..., 0])
            self.labels.append(CLASS_NAMES.index(g.class_name))
            self.size_px.append(float(max(x2 - x1, y2 - y1)))

    def save(self, path: Path) -> None:
        p = self.p
        empty = np.zeros((0, p.size, p.size), np.uint8)
        tmp = path.with_name(path.stem + ".tmp.npz")
        np.savez(
            tmp,
            rgb=np.stack(self.rgb) if self.rgb else np.zeros((0, p.size, p.size, 3), np.uint8),
            thermal=np.stack(self.thermal) if self.thermal else empty,
            y=np.asarray(self.labels, np.int64),
            size_px=np.asarray(self.size_px, np.float32),
        )
        tmp.replace(path)


def mixed_class_scenarios() -> tuple[str, ...]:
    """The suite's scenarios whose targets are of more than one class, in suite order: the scenes
    where a wrong class is most likely, rendered whole for the training crops."""
    from sim_fixtures.scenario import SUITE_DEFAULT
    from sim_fixtures.scenario_table import load_table

    table = load_table()
    return tuple(n for n in SUITE_DEFAULT if len({g.cls for g in table[n].targets}) > 1)


def suite_part(
    seed: int,
    step: int,
    duration_s: float,
    params: CropParams,
    full_length: tuple[str, ...] = (),
    full_step: int | None = None,
) -> _Crops:
    """Crops of every suite scenario rendered with ``seed``: every ``step``-th frame of the first
    ``duration_s``; the scenarios in ``full_length`` for their whole length every ``full_step``-th."""
    from sim_fixtures.scenario import SUITE_DEFAULT, get_scenario

    out = _Crops(params, np.random.default_rng([seed, 31]))
    for name in SUITE_DEFAULT:
        whole = name in full_length
        sc = get_scenario(
            name, seed=seed, width=360, height=360, hfov=0.6, duration_s=None if whole else duration_s
        )
        every = (full_step or step) if whole else step
        for i in range(0, sc.num_frames, every):
            f = sc.render_frame(i, ("rgb", "thermal"))
            out.add(f.images["rgb"], f.images["thermal"], f.gt)
        log.info("suite seed %d %s: %d crops so far", seed, name, len(out.labels))
    return out


def samples_part(n: int, seed: int, params: CropParams) -> _Crops:
    """Crops of ``n`` random simulator samples (360 x 360, as the simulated camera renders)."""
    from sim_fixtures.samples import random_training_sample

    rng = np.random.default_rng(seed)
    out = _Crops(params, np.random.default_rng([seed, 32]))
    for i in range(n):
        s = random_training_sample(rng, width=360, height=360, modalities=("rgb", "thermal"))
        out.add(s.images["rgb"], s.images["thermal"], s.gt)
        if (i + 1) % 1000 == 0:
            log.info("samples: %d/%d, %d crops", i + 1, n, len(out.labels))
    return out


def load_parts(paths: list[Path]) -> dict[str, np.ndarray]:
    """Concatenate saved parts; ``part`` says which file each crop came from."""
    keys = ("rgb", "thermal", "y", "size_px")
    acc: dict[str, list[np.ndarray]] = {k: [] for k in (*keys, "part")}
    for j, path in enumerate(paths):
        with np.load(path) as z:
            for k in keys:
                acc[k].append(z[k])
            acc["part"].append(np.full(len(z["y"]), j, np.int64))
    return {k: np.concatenate(v) for k, v in acc.items()}


def build_parts(
    cache_dir: Path,
    suite_seeds: list[int],
    suite_step: int,
    duration_s: float,
    full_length: tuple[str, ...],
    full_step: int,
    samples: int,
    samples_seed: int,
    params: CropParams,
) -> list[Path]:
    """Make (or reuse) the parts of a training crop cache; returns their paths."""
    cache_dir.mkdir(parents=True, exist_ok=True)
    paths = []
    for seed in suite_seeds:
        path = cache_dir / f"suite_s{seed}_step{suite_step}_{duration_s:g}s.npz"
        if not path.is_file():
            suite_part(seed, suite_step, duration_s, params, full_length, full_step).save(path)
        paths.append(path)
    if samples:
        path = cache_dir / f"samples_{samples}_seed{samples_seed}.npz"
        if not path.is_file():
            samples_part(samples, samples_seed, params).save(path)
        paths.append(path)
    return paths
