"""``eyeinsky train classifier_sim``: the simulated camera's crop encoder and its prototypes.

The real encoders never saw a rendered target: the simulator's helicopter reads "drone" at 22 px
with either camera, whatever prototypes sit beside it. This trains an EfficientNet-Lite0 encoder
(``training.sim_encoder_model``: a frozen front, the last ``tail_blocks`` blocks fine-tuned, an
embedding head; the RGB teacher's loss) on simulator crops, both cameras in one encoder (thermal
crops are grey replicated to three channels, as the runtime feeds them), and
writes one prototype file per camera. The simulator profile loads them; real cameras keep their
encoders and prototype files, untouched.

Data (``training.sim_crops``): the suite rendered with tuning seeds and random simulator samples;
another tuning seed's crops calibrate (open-set threshold, softmax temperature) and report per crop.
Resumable: the front's outputs are cached once per crop (batch by batch) and a checkpoint is written
every epoch in ``out_dir``; each epoch's batches are drawn from the epoch's own seed, so a resumed run
trains as an uninterrupted one.

    python -m training.sim_encoder_train --config configs/train/classifier_sim.yaml
"""

from __future__ import annotations

import argparse
import json
import logging
import time
from pathlib import Path
from typing import Literal

import numpy as np
import torch
from pydantic import Field

from common.config_loading import load_yaml_model
from perception.classification.prototypes import PrototypeClassifier
from perception.types import CLASS_NAMES
from training.classifier_common import (
    NUM_CLASSES,
    EncoderTrainConfig,
    one_cycle_schedule,
)
from training.classifier_losses import (
    class_weights_from_labels,
    teacher_loss,
)
from training.classifier_metrics import per_class_f1
from training.classifier_model import export_onnx
from training.classifier_train import _setup
from training.sim_crops import CropParams, build_parts, load_parts, mixed_class_scenarios
from training.sim_encoder_model import SimCropEncoder, front_features
from training.sim_prototypes import calibrate_temperature, class_prototypes

log = logging.getLogger(__name__)
MODALITIES = ("rgb", "ir")


class SimEncoderTrainConfig(EncoderTrainConfig):
    """Settings of the simulated camera's encoder (configs/train/classifier_sim.yaml)."""

    out_dir: str = Field("work/classifier/sim_encoder", description="checkpoint, log and feature caches")
    cache: str = Field("work/classifier/sim", description="folder of the crop cache's parts")
    suite_seeds: list[int] = Field([1, 2, 3, 4], description="suite seeds rendered for training")
    suite_step: int = Field(4, ge=1, description="every n-th frame of the suite's scenarios")
    suite_duration_s: float = Field(8.0, gt=0, description="seconds of each suite scenario")
    whole_mixed_class: bool = Field(
        True, description="render whole every suite scenario whose targets are of more than one class"
    )
    full_step: int = Field(3, ge=1, description="every n-th frame of the scenarios rendered whole")
    samples: int = Field(6000, ge=0, description="random simulator samples")
    samples_seed: int = Field(30, description="generator seed of the random samples")
    max_suite_crops_per_class: int = Field(1500, ge=1, description="suite crops per class kept")
    max_sample_crops_per_class: int = Field(800, ge=1, description="sample crops per class kept")
    jitter_shift: float = Field(0.08, ge=0, description="training box centre jitter (x longer side)")
    jitter_scale: float = Field(0.12, ge=0, description="training box log-scale jitter")
    calibration_seeds: list[int] = Field([0], description="suite seeds for calibration and the report")
    calibration_step: int = Field(6, ge=1, description="every n-th frame for calibration")
    padding: float = Field(1.5, ge=1.0, description="crop side / longer box side (the runtime's)")
    min_crop_px: float = Field(32.0, ge=1.0, description="smallest crop side in frame pixels")
    tail_blocks: int = Field(
        0, ge=0, le=16, description="last MBConv blocks of the backbone trained (0: the backbone frozen)"
    )
    tail_lr_scale: float = Field(0.1, gt=0, description="the tail's peak learning rate / the head's")
    flip_augment: bool = Field(False, description="train on mirrored crops too (half the batches' crops)")
    hidden: int = Field(256, ge=0, description="hidden width of the head (0: one linear layer)")
    head_dropout: float = Field(0.2, ge=0, lt=1, description="dropout before the head's last layer")
    lr: float = Field(1e-3, gt=0, description="peak learning rate (one-cycle)")
    batch_size: int = Field(128, ge=2, description="crops per step")
    epochs: int = Field(30, ge=1, description="passes over the crops of every camera")
    logit_scale: float = Field(14.0, gt=0, description="scale of the cosine logits of the focal loss")
    supcon_weight: float = Field(0.5, ge=0, description="weight of the supervised contrastive term")
    prototype_k: int = Field(8, ge=1, description="most prototypes per class (k-means)")
    crops_per_prototype: int = Field(200, ge=1, description="one prototype per this many crops")
    modalities: list[Literal["rgb", "ir"]] = Field(
        ["rgb", "ir"], description="cameras whose crops train the head and get a prototype file"
    )
    export_encoder: str = Field("models/classifier/sim_encoder.onnx", description="ONNX encoder written")
    export_prototypes: str = Field("models/classifier/prototypes_rgb_sim.npz", description="RGB prototypes")
    export_prototypes_ir: str = Field("models/classifier/prototypes_ir_sim.npz", description="IR prototypes")


def _grey3(a: np.ndarray) -> np.ndarray:
    return np.repeat(a[..., None], 3, axis=-1)


def _cap(d: dict, keep: np.ndarray) -> dict:
    return {k: v[keep] for k, v in d.items()}


def _capped(d: dict, sample_part: int | None, suite_cap: int, sample_cap: int, seed: int) -> dict:
    """At most ``suite_cap`` suite crops and ``sample_cap`` sample crops per class (drones dominate
    the suite; the frozen features cost a full forward pass per crop)."""
    rng = np.random.default_rng(seed)
    keep = []
    is_sample = d["part"] == sample_part if sample_part is not None else np.zeros(len(d["y"]), bool)
    for c in range(NUM_CLASSES):
        for mask, cap in ((~is_sample, suite_cap), (is_sample, sample_cap)):
            idx = np.flatnonzero(mask & (d["y"] == c))
            keep.append(np.sort(rng.permutation(idx)[:cap]))
    return _cap(d, np.sort(np.concatenate(keep)))


def _data(cfg: SimEncoderTrainConfig) -> tuple[dict, dict]:
    cache = Path(cfg.cache)
    jit = CropParams(cfg.crop_size, cfg.padding, cfg.min_crop_px, cfg.jitter_shift, cfg.jitter_scale)
    whole = mixed_class_scenarios() if cfg.whole_mixed_class else ()
    parts = build_parts(
        cache / "train",
        cfg.suite_seeds,
        cfg.suite_step,
        cfg.suite_duration_s,
        whole,
        cfg.full_step,
        cfg.samples,
        cfg.samples_seed,
        jit,
    )
    exact = CropParams(cfg.crop_size, cfg.padding, cfg.min_crop_px)
    calib = build_parts(
        cache / "calib",
        cfg.calibration_seeds,
        cfg.calibration_step,
        cfg.suite_duration_s,
        whole,
        cfg.calibration_step,
        0,
        0,
        exact,
    )
    sample_part = len(parts) - 1 if cfg.samples else None
    train = _capped(
        load_parts(parts),
        sample_part,
        cfg.max_suite_crops_per_class,
        cfg.max_sample_crops_per_class,
        cfg.seed,
    )
    return train, load_parts(calib)


def _images(d: dict, modality: str, idx: np.ndarray | slice = slice(None)) -> np.ndarray:
    return d["rgb"][idx] if modality == "rgb" else _grey3(d["thermal"][idx])


def _features(
    model: SimCropEncoder, d: dict, out: Path, tag: str, modalities=MODALITIES, flip: bool = False
) -> dict[str, torch.Tensor]:
    """The front's cached outputs of ``d``'s crops per camera (``flip``: of their mirror images)."""
    kind = "pooled" if not model.tail_blocks else f"front{model.split}"
    suffix = "_flip" if flip else ""
    return {
        m: front_features(model, _images(d, m), out / f"{kind}_{tag}_{m}{suffix}.pt", flip=flip)
        for m in modalities
    }


@torch.no_grad()
def _embed(model: SimCropEncoder, f: torch.Tensor) -> np.ndarray:
    model.eval()
    if not len(f):
        return np.zeros((0, model.head(torch.zeros(1, 1280)).shape[1]), np.float32)
    return torch.cat([model.embed_front(f[i : i + 512].float()) for i in range(0, len(f), 512)]).numpy()


def _per_crop(model, feats, train_y, cal_feats, cal_y) -> dict[str, float]:
    """Per-crop macro-F1 per camera on the calibration crops, class-mean prototypes (a quick check)."""
    out = {}
    for m in feats:
        protos, owner = class_prototypes(_embed(model, feats[m]), train_y, 1)
        pred = PrototypeClassifier(protos, CLASS_NAMES, prototype_class=owner).predict_indices(
            _embed(model, cal_feats[m])
        )
        out[m] = per_class_f1(cal_y, pred)["macro_f1"]
    return out


def _resume(ckpt: Path, model: SimCropEncoder, anchors, opt) -> int:
    """Load the last checkpoint; returns the next epoch (0 without one)."""
    if not ckpt.is_file():
        return 0
    ck = torch.load(ckpt, weights_only=True)
    if ck.get("tail_blocks", 0) != model.tail_blocks:
        raise ValueError(f"{ckpt}: trained with tail_blocks {ck.get('tail_blocks', 0)}; use --fresh or --out")
    model.head.load_state_dict(ck["head"])
    if model.tail_blocks:
        model.backbone.load_state_dict(ck["backbone"])
    anchors.data.copy_(ck["anchors"])
    opt.load_state_dict(ck["opt"])
    log.info("resumed from %s at epoch %d", ckpt, ck["epoch"] + 1)
    return ck["epoch"] + 1


def _save(ckpt: Path, model: SimCropEncoder, anchors, opt, epoch: int) -> None:
    state = {
        "head": model.head.state_dict(),
        "anchors": anchors.detach(),
        "opt": opt.state_dict(),
        "epoch": epoch,
        "tail_blocks": model.tail_blocks,
    }
    if model.tail_blocks:
        state["backbone"] = model.backbone.state_dict()
    tmp = ckpt.with_suffix(".tmp")
    torch.save(state, tmp)
    tmp.replace(ckpt)


def fit(
    model: SimCropEncoder,
    views: list[torch.Tensor],
    labels: torch.Tensor,
    cfg: SimEncoderTrainConfig,
    ckpt: Path,
    resume: bool = True,
    anchors_init: torch.Tensor | None = None,
    report=None,
) -> None:
    """Train ``model``'s head (and tail) on cached front outputs: ``views`` (the same crops, e.g.
    plain and mirrored, N x ...) with ``labels`` (N), a checkpoint in ``ckpt`` every epoch.

    ``anchors_init`` (classes x dim) starts the loss's class anchors (a warm-started encoder's class
    means), else they start random. ``report(epoch)`` adds to each epoch's log line.
    """
    anchors = torch.nn.Parameter(
        anchors_init.clone() if anchors_init is not None else torch.randn(NUM_CLASSES, cfg.dim) * 0.1
    )
    groups = [{"params": list(model.head.parameters()) + [anchors], "lr": cfg.lr}]
    if model.tail_blocks:
        groups.append({"params": model.tail_parameters(), "lr": cfg.lr * cfg.tail_lr_scale})
    opt = torch.optim.AdamW(groups, lr=cfg.lr, weight_decay=cfg.weight_decay)
    weights = class_weights_from_labels(labels, NUM_CLASSES)
    start = _resume(ckpt, model, anchors, opt) if resume else 0
    steps = len(labels) // cfg.batch_size
    sched = one_cycle_schedule(opt, [g["lr"] for g in groups], steps, cfg.epochs, start)
    for epoch in range(start, cfg.epochs):
        # Each epoch draws its own permutation and views from a generator seeded by the epoch, so a
        # resumed run sees the batches an uninterrupted one would.
        erng = np.random.default_rng([cfg.seed, epoch])
        model.train()
        perm = torch.from_numpy(erng.permutation(len(labels)))
        view = torch.from_numpy(erng.integers(0, len(views), len(labels)))
        t0, tot = time.time(), 0.0
        for s in range(steps):
            idx = perm[s * cfg.batch_size : (s + 1) * cfg.batch_size]
            x = views[0][idx]
            for v in range(1, len(views)):
                pick = view[idx] == v
                x[pick] = views[v][idx[pick]]
            z = model.embed_front(x.float())
            loss = teacher_loss(
                z,
                labels[idx],
                anchors,
                weights,
                logit_scale=cfg.logit_scale,
                focal_gamma=cfg.focal_gamma,
                supcon_weight=cfg.supcon_weight,
                supcon_temperature=cfg.supcon_temperature,
            )
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            tot += loss.item()
        msg = f"epoch {epoch} loss {tot / max(steps, 1):.4f} ({time.time() - t0:.1f}s)"
        log.info(msg + (report(epoch) if report else ""))
        _save(ckpt, model, anchors, opt, epoch)


def run(config_path: str | None, resume: bool = True, out_dir: str | None = None) -> int:
    cfg = load_yaml_model(config_path, SimEncoderTrainConfig) if config_path else SimEncoderTrainConfig()
    out = Path(out_dir or cfg.out_dir)
    _setup(out)
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    model = SimCropEncoder(cfg.dim, cfg.hidden, cfg.head_dropout, cfg.tail_blocks)
    train, calib = _data(cfg)
    log.info(
        "crops: train %s, calibration %s",
        np.bincount(train["y"], minlength=NUM_CLASSES).tolist(),
        np.bincount(calib["y"], minlength=NUM_CLASSES).tolist(),
    )
    feats = _features(model, train, out, "train", cfg.modalities)
    cal_feats = _features(model, calib, out, "calib", cfg.modalities)
    # Cameras named together train one encoder: a thermal crop is another view of the same class.
    views = [torch.cat([feats[m] for m in cfg.modalities])]
    if cfg.flip_augment:
        flipped = _features(model, train, out, "train", cfg.modalities, flip=True)
        views.append(torch.cat([flipped[m] for m in cfg.modalities]))
    labels = torch.from_numpy(np.concatenate([train["y"]] * len(cfg.modalities)))

    def epoch_report(epoch: int) -> str:
        if epoch % 5 == 4 or epoch == cfg.epochs - 1:
            pc = _per_crop(model, feats, train["y"], cal_feats, calib["y"])
            return f" calibration per-crop macro-F1 {pc}"
        return ""

    fit(model, views, labels, cfg, out / "last.pt", resume, report=epoch_report)
    model.eval()
    enc_path = export_onnx(model, cfg.export_encoder, cfg.crop_size)
    report = write_prototypes(cfg, model, feats, train, cal_feats, calib)
    report["encoder"] = str(enc_path)
    (out / "report.json").write_text(json.dumps(report, indent=2) + "\n")
    log.info("final: %s", json.dumps(report))
    return 0


def _balanced(y: np.ndarray, per_class: int, seed: int) -> np.ndarray:
    rng = np.random.default_rng(seed)
    idx = [rng.permutation(np.flatnonzero(y == c))[:per_class] for c in range(NUM_CLASSES)]
    return np.sort(np.concatenate(idx))


def write_prototypes(
    cfg: SimEncoderTrainConfig, model: SimCropEncoder, feats: dict, train: dict, cal_feats: dict, calib: dict
) -> dict:
    """Prototypes per camera (k-means per class over its training embeddings), calibrated on the
    calibration crops (open-set threshold: a percentile of the best cosine; temperature: least NLL);
    one ``.npz`` + ``.json`` per camera."""
    report: dict = {"train_crops": np.bincount(train["y"], minlength=NUM_CLASSES).tolist()}
    for m, path in (("rgb", cfg.export_prototypes), ("ir", cfg.export_prototypes_ir)):
        if m not in cfg.modalities:
            continue
        emb = _embed(model, feats[m])
        protos, owner = class_prototypes(emb, train["y"], cfg.prototype_k, cfg.seed, cfg.crops_per_prototype)
        cal = _embed(model, cal_feats[m])
        clf = PrototypeClassifier(protos, CLASS_NAMES, -1.0, 0.05, owner)
        best = clf.similarities(cal).max(axis=1)
        clf.unknown_threshold = float(np.percentile(best, cfg.unknown_percentile))
        clf.temperature = calibrate_temperature(clf, cal, calib["y"])
        metrics = per_class_f1(calib["y"], clf.predict_indices(cal))
        save_prototype_file(
            clf,
            cfg,
            owner,
            path,
            "sim",
            {
                "train": {
                    "suite_seeds": cfg.suite_seeds,
                    "samples": cfg.samples,
                    "crops": report["train_crops"],
                },
                "calibration_seeds": cfg.calibration_seeds,
                "calibration_per_crop": metrics,
            },
        )
        report[m] = {"calibration_per_crop": metrics, "temperature": clf.temperature}
    return report


def save_prototype_file(
    clf: PrototypeClassifier, cfg: SimEncoderTrainConfig, owner: np.ndarray, path, source: str, extra: dict
) -> None:
    """``clf`` as a prototype ``.npz`` (written whole, then renamed: never torn) and its ``.json``:
    the fields every sim prototype file carries, then ``extra`` (how it was made)."""
    out = Path(path)
    out.parent.mkdir(parents=True, exist_ok=True)
    tmp = out.with_name(out.stem + ".tmp.npz")
    clf.save(tmp, crop_size=cfg.crop_size, prototype_source=np.array([source] * len(owner)))
    tmp.replace(out)
    side = {
        "class_names": list(CLASS_NAMES),
        "encoder": Path(cfg.export_encoder).name,
        "prototypes_per_class": np.bincount(owner, minlength=NUM_CLASSES).tolist(),
        "unknown_threshold": clf.unknown_threshold,
        "temperature": clf.temperature,
        "crop_size": cfg.crop_size,
        **extra,
    }
    out.with_suffix(".json").write_text(json.dumps(side, indent=2) + "\n")


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--config", default="configs/train/classifier_sim.yaml")
    ap.add_argument("--out", help="work directory (checkpoints, log, feature caches)")
    ap.add_argument("--fresh", action="store_true", help="ignore an existing checkpoint")
    args = ap.parse_args()
    logging.basicConfig(level=logging.INFO, format="%(message)s")
    raise SystemExit(run(args.config, resume=not args.fresh, out_dir=args.out))


if __name__ == "__main__":
    main()
