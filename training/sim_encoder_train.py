"""``eyeinsky train classifier_sim``: the simulated camera's crop encoder and its prototypes.

The real encoders never saw a rendered target: the simulator's helicopter reads "drone" at 22 px
with either camera, whatever prototypes sit beside it. This trains a twin of the RGB teacher
(EfficientNet-Lite0 + LoRA + embedding head, same loss) on simulator crops, both cameras in one
encoder (thermal crops are grey replicated to three channels, as the runtime feeds them), and
writes one prototype file per camera. The simulator profile loads them; real cameras keep their
encoders and prototype files, untouched.

Data (``training.sim_crops``): the suite rendered with tuning seeds and random simulator samples;
another tuning seed's crops calibrate (open-set threshold, softmax temperature) and report per crop.
Resumable: a checkpoint every epoch in ``out_dir``.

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


class SimCropEncoder(torch.nn.Module):
    """The ImageNet EfficientNet-Lite0, frozen, with a trained embedding head: RGB [0, 1] crops
    (N x 3 x S x S) -> L2-normalised embeddings (N x dim)."""

    def __init__(self, dim: int = 128, hidden: int = 256, dropout: float = 0.2) -> None:
        super().__init__()
        from training.models.efficientnet_lite import HEAD_CHANNELS, build_lite0

        self.backbone = build_lite0(pretrained=True).eval()
        for p in self.backbone.parameters():
            p.requires_grad_(False)
        if hidden:
            self.head = torch.nn.Sequential(
                torch.nn.Linear(HEAD_CHANNELS, hidden),
                torch.nn.ReLU(),
                torch.nn.Dropout(dropout),
                torch.nn.Linear(hidden, dim),
            )
        else:
            self.head = torch.nn.Linear(HEAD_CHANNELS, dim)

    def pooled(self, x: torch.Tensor) -> torch.Tensor:
        """The backbone's pooled 1280-d features (cacheable: the backbone does not train)."""
        from training.models.efficientnet_lite import normalize_input

        b = self.backbone
        y = b.act(b._bn0(b._conv_stem(normalize_input(x))))
        for block in b._blocks:
            y = block(y)
        return b.act(b._bn1(b._conv_head(y))).mean(dim=(2, 3))

    def embed_pooled(self, f: torch.Tensor) -> torch.Tensor:
        return torch.nn.functional.normalize(self.head(f), dim=1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.embed_pooled(self.pooled(x))


@torch.no_grad()
def pooled_features(model: SimCropEncoder, images: np.ndarray, path: Path, batch: int = 128) -> torch.Tensor:
    """Pooled features of ``images`` (BGR uint8), cached in ``path`` and resumed batch by batch."""
    from training.classifier_common import images_to_tensor

    done: list[torch.Tensor] = []
    part = path.with_name(path.stem + ".part.pt")
    if path.is_file():
        feats = torch.load(path, weights_only=True)
        if len(feats) == len(images):
            return feats
    if part.is_file():
        done = [torch.load(part, weights_only=True)]
    n = sum(len(d) for d in done)
    model.eval()
    for i in range(n, len(images), batch):
        done.append(model.pooled(images_to_tensor(images[i : i + batch])).half())
        torch.save(torch.cat(done), part)
        log.info("%s: %d/%d", path.name, min(i + batch, len(images)), len(images))
    feats = torch.cat(done) if done else torch.zeros(0, 1280)
    torch.save(feats, path)
    part.unlink(missing_ok=True)
    return feats


def _features(
    model: SimCropEncoder, d: dict, out: Path, tag: str, modalities=MODALITIES
) -> dict[str, torch.Tensor]:
    return {m: pooled_features(model, _images(d, m), out / f"pooled_{tag}_{m}.pt") for m in modalities}


@torch.no_grad()
def _embed(model: SimCropEncoder, f: torch.Tensor) -> np.ndarray:
    model.eval()
    return model.embed_pooled(f.float()).numpy()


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


def run(config_path: str | None, resume: bool = True, out_dir: str | None = None) -> int:
    cfg = load_yaml_model(config_path, SimEncoderTrainConfig) if config_path else SimEncoderTrainConfig()
    out = Path(out_dir or cfg.out_dir)
    _setup(out)
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    model = SimCropEncoder(cfg.dim, cfg.hidden, cfg.head_dropout)
    train, calib = _data(cfg)
    log.info(
        "crops: train %s, calibration %s",
        np.bincount(train["y"], minlength=NUM_CLASSES).tolist(),
        np.bincount(calib["y"], minlength=NUM_CLASSES).tolist(),
    )
    feats = _features(model, train, out, "train", cfg.modalities)
    cal_feats = _features(model, calib, out, "calib", cfg.modalities)
    # Cameras named together train one head: a thermal crop is another view of the same class.
    x_all = torch.cat([feats[m] for m in cfg.modalities]).float()
    labels = torch.from_numpy(np.concatenate([train["y"]] * len(cfg.modalities)))
    anchors = torch.nn.Parameter(torch.randn(NUM_CLASSES, cfg.dim) * 0.1)
    params = list(model.head.parameters()) + [anchors]
    opt = torch.optim.AdamW(params, lr=cfg.lr, weight_decay=cfg.weight_decay)
    weights = class_weights_from_labels(labels, NUM_CLASSES)
    ckpt = out / "last.pt"
    start = 0
    if resume and ckpt.is_file():
        ck = torch.load(ckpt, weights_only=True)
        model.head.load_state_dict(ck["head"])
        anchors.data.copy_(ck["anchors"])
        opt.load_state_dict(ck["opt"])
        start = ck["epoch"] + 1
        log.info("resumed from %s at epoch %d", ckpt, start)
    steps = len(labels) // cfg.batch_size
    sched = one_cycle_schedule(opt, cfg.lr, steps, cfg.epochs, start)
    for epoch in range(start, cfg.epochs):
        model.head.train()
        perm = torch.from_numpy(rng.permutation(len(labels)))
        t0, tot = time.time(), 0.0
        for s in range(steps):
            idx = perm[s * cfg.batch_size : (s + 1) * cfg.batch_size]
            z = model.embed_pooled(x_all[idx])
            y = labels[idx]
            loss = teacher_loss(
                z,
                y,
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
        if epoch % 5 == 4 or epoch == cfg.epochs - 1:
            msg += (
                f" calibration per-crop macro-F1 {_per_crop(model, feats, train['y'], cal_feats, calib['y'])}"
            )
        log.info(msg)
        tmp = ckpt.with_suffix(".tmp")
        state = {"head": model.head.state_dict(), "anchors": anchors.detach(), "opt": opt.state_dict()}
        torch.save(state | {"epoch": epoch}, tmp)
        tmp.replace(ckpt)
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
        out = Path(path)
        out.parent.mkdir(parents=True, exist_ok=True)
        tmp = out.with_name(out.stem + ".tmp.npz")
        clf.save(tmp, crop_size=cfg.crop_size, prototype_source=np.array(["sim"] * len(protos)))
        tmp.replace(out)
        side = {
            "class_names": list(CLASS_NAMES),
            "encoder": Path(cfg.export_encoder).name,
            "prototypes_per_class": np.bincount(owner, minlength=NUM_CLASSES).tolist(),
            "unknown_threshold": clf.unknown_threshold,
            "temperature": clf.temperature,
            "crop_size": cfg.crop_size,
            "train": {"suite_seeds": cfg.suite_seeds, "samples": cfg.samples, "crops": report["train_crops"]},
            "calibration_seeds": cfg.calibration_seeds,
            "calibration_per_crop": metrics,
        }
        out.with_suffix(".json").write_text(json.dumps(side, indent=2) + "\n")
        report[m] = {"calibration_per_crop": metrics, "temperature": clf.temperature}
    return report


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
