"""Fine-tune the shipped sim encoder on the runtime's own crops (the tracker's boxes, as cut at run time).

The shipped encoder (``training.sim_encoder_train``) learned from crops cut around ground-truth boxes
of a few suite seeds and random samples. At run time the crop is centred on the tracker's box: in
thermal the detector boxes the warm part of a target, a far helicopter is a few blurred pixels, and
the runtime's crops of small drones and birds look unlike any training crop. This starts from the
shipped encoder (``training.sim_encoder_warmstart``: its tail and head read back from the ONNX file)
and trains the same tail and head on, per camera:

- the runtime crops of ``bench.class_replay`` recordings of training seeds (100-999; never a tuning
  or held-out seed), each labelled with the class of the target its box pairs with (IoU 0.5);
- random simulator samples (every class; ground-truth boxes, jittered), which keep the looks the
  recordings do not hold;
- random samples of helicopters only, the rarest class of the suite (one per mixed scene).

Prototypes per camera are clustered from the training crops' embeddings; the open-set threshold and
the softmax temperature are fitted on the runtime crops of calibration recordings (other training
seeds). Resumable as ``training.sim_encoder_train`` (parts, front caches, per-epoch checkpoint).

    python -m training.sim_encoder_finetune --config configs/train/classifier_sim_finetune.yaml
"""

from __future__ import annotations

import argparse
import glob
import hashlib
import json
import logging
from pathlib import Path

import numpy as np
import torch
from pydantic import Field

from common.config_loading import load_yaml_model
from perception.classification.prototypes import PrototypeClassifier
from perception.types import CLASS_NAMES
from training.classifier_common import NUM_CLASSES
from training.classifier_metrics import per_class_f1
from training.classifier_model import export_onnx
from training.classifier_train import _setup
from training.sim_crops import CropParams, _Crops, load_parts
from training.sim_encoder_model import SimCropEncoder, front_features
from training.sim_encoder_prototypes import capped, runtime_crops
from training.sim_encoder_train import SimEncoderTrainConfig, _capped, _embed, fit, save_prototype_file
from training.sim_encoder_warmstart import load_onnx_encoder, max_abs_difference
from training.sim_prototypes import calibrate_temperature, class_prototypes

log = logging.getLogger(__name__)
CAMERAS = {"rgb": "rgb", "ir": "thermal"}  # prototype file's camera -> recording's modality


class SimEncoderFinetuneConfig(SimEncoderTrainConfig):
    """Settings of the runtime-crop fine-tune (configs/train/classifier_sim_finetune.yaml)."""

    init_encoder: str = Field(
        "models/classifier/sim_encoder.onnx", description="exported sim encoder the tail and head start from"
    )
    runtime_train: list[str] = Field(
        default_factory=list,
        description="class_replay recordings (globs) of training seeds 100-999 (calibration ones left out)",
    )
    runtime_calibration: list[str] = Field(
        default_factory=list, description="recordings (globs) of other training seeds: threshold, temperature"
    )
    runtime_step: int = Field(1, ge=1, description="every n-th crop of a recorded track")
    max_runtime_crops_per_class: int = Field(1500, ge=1, description="runtime crops per class and camera")
    helicopter_samples: int = Field(0, ge=0, description="random samples of helicopters only")
    helicopter_samples_seed: int = Field(41, description="generator seed of the helicopter samples")
    helicopter_sample_px: tuple[float, float] = Field(
        (8.0, 40.0), description="box sizes (longer side, px) of the helicopter samples kept"
    )


def recording_paths(patterns: list[str]) -> list[Path]:
    """The files the globs name, sorted, each once; a glob that names nothing is an error."""
    out: list[Path] = []
    for p in patterns:
        hits = sorted(glob.glob(p))
        if not hits:
            raise SystemExit(f"no recording matches {p!r}")
        out += [Path(h) for h in hits if Path(h) not in out]
    return out


def train_and_calibration(cfg: SimEncoderFinetuneConfig) -> tuple[list[Path], list[Path]]:
    """The training and the calibration recordings; a calibration recording never trains."""
    cal = recording_paths(cfg.runtime_calibration)
    return [p for p in recording_paths(cfg.runtime_train) if p not in cal], cal


def samples_part_of(n: int, seed: int, params: CropParams, classes: tuple[str, ...]) -> _Crops:
    """Crops of ``n`` random samples of ``classes`` (360 x 360, as the simulated camera renders)."""
    from sim_fixtures.samples import random_training_sample

    rng = np.random.default_rng(seed)
    out = _Crops(params, np.random.default_rng([seed, 32]))
    for i in range(n):
        s = random_training_sample(rng, width=360, height=360, classes=classes, modalities=("rgb", "thermal"))
        out.add(s.images["rgb"], s.images["thermal"], s.gt)
        if (i + 1) % 500 == 0:
            log.info("samples %s: %d/%d, %d crops", ",".join(classes), i + 1, n, len(out.labels))
    return out


def sample_parts(cfg: SimEncoderFinetuneConfig) -> list[Path]:
    """Make (or reuse) the random-sample parts; returns their paths."""
    cache = Path(cfg.cache) / "train"
    cache.mkdir(parents=True, exist_ok=True)
    jit = CropParams(cfg.crop_size, cfg.padding, cfg.min_crop_px, cfg.jitter_shift, cfg.jitter_scale)
    paths = []
    for n, seed, classes, tag in (
        (cfg.samples, cfg.samples_seed, CLASS_NAMES, "samples"),
        (cfg.helicopter_samples, cfg.helicopter_samples_seed, ("helicopter",), "helicopter_samples"),
    ):
        if not n:
            continue
        path = cache / f"{tag}_{n}_seed{seed}.npz"
        if not path.is_file():
            samples_part_of(n, seed, jit, tuple(classes)).save(path)
        paths.append(path)
    return paths


def _three(crops: list[np.ndarray]) -> np.ndarray:
    """Crops as N x S x S x 3 (a grey crop replicated, as the runtime feeds it)."""
    return np.stack([c if c.ndim == 3 else np.repeat(c[..., None], 3, axis=-1) for c in crops])


def camera_sets(cfg: SimEncoderFinetuneConfig) -> tuple[dict, dict]:
    """Training and calibration crops per camera. Training: ``{cam: [(images N x S x S x 3, labels N,
    source, kept mask or None), ...]}``, one block per recording (source "runtime") and one of samples
    ("samples"), each block's front output cached on its own; calibration: ``{cam: (images, labels)}``."""
    train_rec, cal_rec = train_and_calibration(cfg)
    parts = sample_parts(cfg)
    samples = load_parts(parts) if parts else None
    if samples is not None:
        # The first part is the all-class samples (capped per class); helicopters-only are kept whole.
        all_part = 0 if cfg.samples else None
        samples = _capped(samples, all_part, 10**9, cfg.max_sample_crops_per_class, cfg.seed)
        # A helicopter of a few pixels is a blob like any other class's: those samples would teach
        # the encoder that every blob may be a helicopter.
        # (Kept as a mask: the front's cache is of the whole capped part.)
        lo, hi = cfg.helicopter_sample_px
        heli = samples["part"] == (len(parts) - 1 if cfg.helicopter_samples else -1)
        samples_keep = ~heli | ((samples["size_px"] >= lo) & (samples["size_px"] <= hi))
    train, cal = {}, {}
    for cam in cfg.modalities:
        mod = CAMERAS[cam]
        blocks = []
        for rec in train_rec:  # one block per recording: its front output is cached as it arrives
            crops, y, _ = runtime_crops([rec], mod, cfg.runtime_step)
            if len(y):
                blocks.append((_three(crops), y, "runtime", None))
        if samples is not None:
            s_img = samples["rgb"] if cam == "rgb" else np.repeat(samples["thermal"][..., None], 3, axis=-1)
            blocks.append((s_img, samples["y"], "samples", samples_keep))
        train[cam] = blocks
        ccrops, cy, _ = runtime_crops(cal_rec, mod) if cal_rec else ([], np.zeros(0, int), 0)
        cal[cam] = (
            _three(ccrops) if ccrops else np.zeros((0, cfg.crop_size, cfg.crop_size, 3), np.uint8),
            cy,
        )
    return train, cal


def select_runtime(
    blocks: list[tuple[torch.Tensor, np.ndarray, str, np.ndarray | None]], per_class: int, seed: int
) -> tuple[torch.Tensor, np.ndarray, np.ndarray]:
    """Front outputs, labels and source (0 runtime, 1 samples) of the training crops: at most
    ``per_class`` runtime crops of each class over all recordings (drones outnumber the rest), and
    the sample crops a block's mask keeps (all without one)."""
    rt = [b for b in blocks if b[2] == "runtime"]
    rest = [b for b in blocks if b[2] != "runtime"]
    f_parts, y_parts, s_parts = [], [], []
    if rt:
        y = np.concatenate([b[1] for b in rt])
        keep = capped(y, per_class, seed)
        f_parts.append(torch.cat([b[0] for b in rt])[torch.from_numpy(keep)])
        y_parts.append(y[keep])
        s_parts.append(np.zeros(len(keep), np.int64))
    for f, y, _, mask in rest:
        idx = np.arange(len(y)) if mask is None else np.flatnonzero(mask)
        f_parts.append(f[torch.from_numpy(idx)])
        y_parts.append(y[idx])
        s_parts.append(np.ones(len(idx), np.int64))
    return torch.cat(f_parts), np.concatenate(y_parts), np.concatenate(s_parts)


def _key(images: np.ndarray) -> str:
    return hashlib.blake2b(images.tobytes(), digest_size=8).hexdigest()


def _front(model: SimCropEncoder, images: np.ndarray, out: Path, tag: str) -> torch.Tensor:
    """The front's output of ``images``, cached under a name of their content."""
    return front_features(model, images, out / f"front{model.split}_{tag}_{_key(images)}.pt")


def run(config_path: str | None, resume: bool = True, out_dir: str | None = None) -> int:
    cfg = (
        load_yaml_model(config_path, SimEncoderFinetuneConfig) if config_path else SimEncoderFinetuneConfig()
    )
    out = Path(out_dir or cfg.out_dir)
    _setup(out)
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    model = SimCropEncoder(cfg.dim, cfg.hidden, cfg.head_dropout, cfg.tail_blocks)
    load_onnx_encoder(model, cfg.init_encoder)
    log.info(
        "warm start from %s (max difference %.2e)",
        cfg.init_encoder,
        max_abs_difference(model, cfg.init_encoder),
    )
    train, cal = camera_sets(cfg)
    feats, y_of, src_of = {}, {}, {}
    for c in cfg.modalities:
        f, y, src = select_runtime(
            [(_front(model, img, out, f"{tag}_{c}"), yb, tag, keep) for img, yb, tag, keep in train[c]],
            cfg.max_runtime_crops_per_class,
            cfg.seed,
        )
        feats[c], y_of[c], src_of[c] = f, y, src
        log.info(
            "%s crops: train %s (runtime %d), calibration %s",
            c,
            np.bincount(y, minlength=NUM_CLASSES).tolist(),
            int(np.sum(src == 0)),
            np.bincount(cal[c][1], minlength=NUM_CLASSES).tolist(),
        )
    cal_feats = {c: _front(model, cal[c][0], out, f"calib_{c}") for c in cfg.modalities}
    views = [torch.cat([feats[c] for c in cfg.modalities])]
    labels = torch.from_numpy(np.concatenate([y_of[c] for c in cfg.modalities]))
    # The loss's class anchors start at the warm encoder's class means, so the first steps do not
    # pull its embeddings toward random points.
    emb0 = torch.from_numpy(np.concatenate([_embed(model, feats[c]) for c in cfg.modalities]))
    anchors = torch.stack([emb0[labels == k].mean(0) for k in range(NUM_CLASSES)])
    anchors = torch.nn.functional.normalize(anchors, dim=1)
    fit(model, views, labels, cfg, out / "last.pt", resume, anchors_init=anchors)
    model.eval()
    export_onnx(model, cfg.export_encoder, cfg.crop_size)
    report: dict = {"encoder": cfg.export_encoder}
    for cam, path in (("rgb", cfg.export_prototypes), ("ir", cfg.export_prototypes_ir)):
        if cam in cfg.modalities:
            train_cam = (None, y_of[cam], src_of[cam])
            report[cam] = write_camera_prototypes(
                cfg, model, cam, feats[cam], train_cam, cal_feats[cam], cal[cam], path
            )
    (out / "report.json").write_text(json.dumps(report, indent=2) + "\n")
    log.info("final: %s", json.dumps(report))
    return 0


def write_camera_prototypes(cfg, model, cam, feats, train, cal_feats, cal, path) -> dict:
    """One camera's prototype file (k-means rows per class of its training crops; threshold and
    temperature fitted on its calibration crops) and its ``.json``; returns the calibration figures."""
    emb = _embed(model, feats)
    y, src = train[1], train[2]
    protos, owner = class_prototypes(emb, y, cfg.prototype_k, cfg.seed, cfg.crops_per_prototype)
    clf = PrototypeClassifier(protos, CLASS_NAMES, -1.0, 0.05, owner)
    cemb, cy = _embed(model, cal_feats), cal[1]
    metrics = {}
    if len(cy):
        best = clf.similarities(cemb).max(axis=1)
        clf.unknown_threshold = float(np.percentile(best, cfg.unknown_percentile))
        clf.temperature = calibrate_temperature(clf, cemb, cy)
        metrics = per_class_f1(cy, clf.predict_indices(cemb))
    extra = {
        "train": {
            "init_encoder": Path(cfg.init_encoder).name,
            "runtime_recordings": [str(p) for p in train_and_calibration(cfg)[0]],
            "runtime_crops": np.bincount(y[src == 0], minlength=NUM_CLASSES).tolist(),
            "sample_crops": np.bincount(y[src == 1], minlength=NUM_CLASSES).tolist(),
        },
        "calibration": {
            "runtime_recordings": [str(p) for p in recording_paths(cfg.runtime_calibration)],
            "crops": np.bincount(cy, minlength=NUM_CLASSES).tolist(),
            "per_crop": metrics,
        },
    }
    save_prototype_file(clf, cfg, owner, path, "sim_runtime_finetune", extra)
    return {"calibration_per_crop": metrics, "temperature": clf.temperature}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="configs/train/classifier_sim_finetune.yaml")
    ap.add_argument("--out", help="work directory (checkpoints, log, feature caches)")
    ap.add_argument("--fresh", action="store_true", help="ignore an existing checkpoint")
    ap.add_argument(
        "--fronts-only",
        action="store_true",
        help="render the sample parts, cache the front outputs of every crop there is so far, stop",
    )
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    if args.fronts_only:
        cfg = load_yaml_model(args.config, SimEncoderFinetuneConfig)
        model = SimCropEncoder(cfg.dim, cfg.hidden, cfg.head_dropout, cfg.tail_blocks)
        torch.set_num_threads(cfg.threads)
        out = Path(args.out or cfg.out_dir)
        out.mkdir(parents=True, exist_ok=True)
        train, cal = camera_sets(cfg)
        for cam, blocks in train.items():
            for img, _, src, _ in blocks:
                _front(model, img, out, f"{src}_{cam}")
            _front(model, cal[cam][0], out, f"calib_{cam}")
        raise SystemExit(0)
    raise SystemExit(run(args.config, resume=not args.fresh, out_dir=args.out))


if __name__ == "__main__":
    main()
