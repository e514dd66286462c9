"""Crop caches for classifier training: real clips (RGB + pseudo-IR, IR) and simulator pairs.

Crops are cut once with the runtime crop function (``perception.classification.crops``) and stored as
uint8 arrays in an ``.npz`` so that training epochs never decode video again.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from evaluation.real_footage import ClipInfo, iter_frames, read_labels, read_manifest, split_clips
from perception.classification.crops import pseudo_ir, square_crop
from perception.types import CLASS_NAMES

log = logging.getLogger(__name__)


@dataclass
class CropSet:
    """Crops of one modality with their labels.

    ``images`` is N x S x S x 3 uint8 BGR (grey replicated for IR); ``paired`` is the matching RGB
    crop for pseudo-IR/simulated-thermal crops (N x S x S x 3) or None; ``clip`` names the source
    clip of each crop (val/train split is by clip).
    """

    images: np.ndarray
    labels: np.ndarray
    clip: np.ndarray
    paired: np.ndarray | None = None

    def __len__(self) -> int:
        return int(self.labels.shape[0])

    def subset(self, mask: np.ndarray) -> CropSet:
        return CropSet(
            self.images[mask],
            self.labels[mask],
            self.clip[mask],
            None if self.paired is None else self.paired[mask],
        )


def _clip_crops(
    clip: ClipInfo, size: int, step: int, padding: float, min_size: float, with_pseudo: bool
) -> tuple[list[np.ndarray], list[np.ndarray], list[int]]:
    labels = read_labels(clip)
    crops, pseudo, cls = [], [], []
    for idx, img in iter_frames(clip, step=step):
        boxes = labels.get(idx)
        if not boxes:
            continue
        pir = pseudo_ir(img) if with_pseudo else None
        for name, box in boxes:
            if name not in CLASS_NAMES:
                continue
            crops.append(square_crop(img, box, size, padding, min_size))
            if pir is not None:
                pseudo.append(square_crop(pir, box, size, padding, min_size))
            cls.append(CLASS_NAMES.index(name))
    return crops, pseudo, cls


def build_real_cache(
    out: Path,
    size: int = 96,
    step: int = 5,
    padding: float = 1.5,
    min_size: float = 32.0,
    root: Path | None = None,
    max_clips: int | None = None,
) -> Path:
    """Cut crops from every real clip into ``out`` (npz with rgb/pir/ir arrays and split flags)."""
    clips = read_manifest(root)
    train, val = split_clips(clips)
    val_names = {c.name for c in val}
    arrays: dict[str, list] = {k: [] for k in ("rgb", "pir", "rgb_y", "rgb_clip", "ir", "ir_y", "ir_clip")}
    for n, clip in enumerate(clips[:max_clips] if max_clips else clips):
        is_rgb = clip.modality == "rgb"
        crops, pseudo, cls = _clip_crops(clip, size, step, padding, min_size, with_pseudo=is_rgb)
        key = "rgb" if is_rgb else "ir"
        arrays[key].extend(crops)
        arrays[f"{key}_y"].extend(cls)
        arrays[f"{key}_clip"].extend([clip.name] * len(cls))
        if is_rgb:
            arrays["pir"].extend(pseudo)
        if n % 25 == 0:
            log.info("crops: %d/%d clips", n + 1, len(clips))
    out.parent.mkdir(parents=True, exist_ok=True)
    rgb_clip = np.array(arrays["rgb_clip"])
    ir_clip = np.array(arrays["ir_clip"])
    np.savez(
        out,
        rgb=np.stack(arrays["rgb"]).astype(np.uint8),
        pir=np.stack(arrays["pir"])[..., 0].astype(np.uint8),
        rgb_y=np.array(arrays["rgb_y"], np.int64),
        rgb_clip=rgb_clip,
        rgb_val=np.isin(rgb_clip, list(val_names)),
        ir=np.stack(arrays["ir"])[..., 0].astype(np.uint8),
        ir_y=np.array(arrays["ir_y"], np.int64),
        ir_clip=ir_clip,
        ir_val=np.isin(ir_clip, list(val_names)),
    )
    return out


def _grey3(a: np.ndarray) -> np.ndarray:
    return np.repeat(a[..., None], 3, axis=-1) if a.ndim == 3 else a


def load_real_cache(path: Path) -> dict[str, CropSet]:
    """Split a real crop cache into ``rgb_train/rgb_val/ir_train/ir_val`` crop sets.

    The RGB sets carry the pseudo-IR crop of each RGB crop as ``paired`` (RGB) / images (IR) pairs:
    ``pir_train`` has pseudo-IR images with the RGB crop in ``paired``.
    """
    z = np.load(path)
    rgb = CropSet(z["rgb"], z["rgb_y"], z["rgb_clip"])
    pir = CropSet(_grey3(z["pir"]), z["rgb_y"], z["rgb_clip"], paired=z["rgb"])
    ir = CropSet(_grey3(z["ir"]), z["ir_y"], z["ir_clip"])
    rv, iv = z["rgb_val"], z["ir_val"]
    return {
        "rgb_train": rgb.subset(~rv),
        "rgb_val": rgb.subset(rv),
        "pir_train": pir.subset(~rv),
        "pir_val": pir.subset(rv),
        "ir_train": ir.subset(~iv),
        "ir_val": ir.subset(iv),
    }


def build_sim_cache(
    out: Path,
    n_samples: int,
    size: int = 96,
    padding: float = 1.5,
    min_size: float = 32.0,
    min_box_px: float = 4.0,
    seed: int = 0,
    width: int = 320,
    height: int = 256,
    save_every: int = 50,
) -> Path:
    """Paired simulator crops: ``rgb`` (teacher input) and ``thermal`` (student input) per object.

    Saved every ``save_every`` samples so that a partly finished run is still usable.
    """
    from sim_fixtures.samples import random_training_sample

    rng = np.random.default_rng(seed)
    rgb, thermal, labels = [], [], []

    def _save() -> None:
        if labels:
            tmp = out.with_name(out.stem + ".tmp.npz")
            np.savez(tmp, rgb=np.stack(rgb), thermal=np.stack(thermal)[..., 0], y=np.array(labels, np.int64))
            tmp.replace(out)

    out.parent.mkdir(parents=True, exist_ok=True)
    for i in range(n_samples):
        s = random_training_sample(rng, width=width, height=height)
        for g in s.gt:
            x1, y1, x2, y2 = g.box
            if g.class_name not in CLASS_NAMES or max(x2 - x1, y2 - y1) < min_box_px:
                continue
            rgb.append(square_crop(s.images["rgb"], g.box, size, padding, min_size))
            thermal.append(square_crop(s.images["thermal"], g.box, size, padding, min_size))
            labels.append(CLASS_NAMES.index(g.class_name))
        if (i + 1) % save_every == 0:
            _save()
            log.info("sim crops: %d samples, %d crops", i + 1, len(labels))
    _save()
    return out


def load_sim_cache(path: Path) -> CropSet | None:
    """Simulated thermal crops with their RGB crop in ``paired``; None when the file is absent."""
    if not Path(path).is_file():
        return None
    z = np.load(path)
    return CropSet(_grey3(z["thermal"]), z["y"], np.array(["sim"] * len(z["y"])), paired=z["rgb"])
