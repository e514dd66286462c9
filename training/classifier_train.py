"""``eyeinsky train classifier``: the RGB teacher (Lite0 + LoRA + embedding head).

Loss: class-weighted focal loss on cosine logits against learned class anchors (a cosine-softmax
prototype loss with a fixed temperature) plus supervised contrastive loss. After training, the
prototypes are the mean normalised training embeddings per class; the open-set threshold and the
softmax temperature are calibrated on the validation clips (split by clip, never trained on).
Resumable: a checkpoint with the trainable tensors is written every epoch.
"""

from __future__ import annotations

import json
import logging
import time
from pathlib import Path

import numpy as np
import torch
from pydantic import Field

from common.config_loading import load_yaml_model
from training.classifier_common import (
    NUM_CLASSES,
    EncoderTrainConfig,
    cached_features,
    embed_features,
    export_all,
    load_checkpoint,
    one_cycle_schedule,
    prototype_eval,
    save_checkpoint,
)
from training.classifier_data import build_real_cache, load_real_cache
from training.classifier_losses import (
    class_weights_from_labels,
    teacher_loss,
)
from training.classifier_model import base_encoder, build_encoder
from training.prototype_calibration import calibrate

log = logging.getLogger(__name__)


class TrainClassifierConfig(EncoderTrainConfig):
    """Teacher training settings (configs/train/classifier.yaml)."""

    # The teacher always exports: the student reads its prototypes and the runtime its encoder.
    export_encoder: str = Field(
        "models/classifier/rgb_encoder.onnx", description="ONNX RGB encoder written at the end"
    )
    export_prototypes: str = Field(
        "models/classifier/prototypes_rgb.npz",
        description="RGB prototype file (with threshold and temperature) written at the end",
    )
    frame_step: int = Field(5, description="every n-th frame of each real clip is cut into the crop cache")
    padding: float = Field(
        1.5, description="crop side / longer box side when cutting the cache (the runtime's)"
    )
    min_crop_px: float = Field(32.0, description="smallest crop side in frame pixels when cutting the cache")
    batch_size: int = Field(128, description="crops per optimiser step")
    logit_scale: float = Field(14.0, description="scale of the cosine logits of the focal loss")
    supcon_weight: float = Field(0.5, description="weight of the supervised contrastive term (0: off)")


def _setup(cfg_out: Path) -> None:
    cfg_out.mkdir(parents=True, exist_ok=True)
    path = (cfg_out / "train.log").resolve()
    root = logging.getLogger()
    for h in list(root.handlers):
        if isinstance(h, logging.FileHandler) and Path(h.baseFilename) == path:
            root.removeHandler(h)
            h.close()
    handler = logging.FileHandler(path)
    handler.setFormatter(logging.Formatter("%(asctime)s %(message)s"))
    root.addHandler(handler)
    root.setLevel(logging.INFO)


def teacher_features(cfg: TrainClassifierConfig, model, out: Path) -> dict[str, torch.Tensor | np.ndarray]:
    """Cached frozen features of the RGB train (plain + flipped) and validation crops."""
    cache = Path(cfg.cache)
    if not cache.is_file():
        log.info("building crop cache %s", cache)
        build_real_cache(cache, cfg.crop_size, cfg.frame_step, cfg.padding, cfg.min_crop_px)
    sets = load_real_cache(cache)
    tr, va = sets["rgb_train"], sets["rgb_val"]
    return {
        "train": cached_features(model, tr.images, out / "feat_rgb_train.pt"),
        "train_flip": cached_features(model, tr.images, out / "feat_rgb_train_flip.pt", flip=True),
        "val": cached_features(model, va.images, out / "feat_rgb_val.pt"),
        "train_y": tr.labels,
        "val_y": va.labels,
    }


def run(config_path: str | None, resume: bool = True, out_dir: str | None = None) -> int:
    cfg = load_yaml_model(config_path, TrainClassifierConfig) if config_path else TrainClassifierConfig()
    out = Path(out_dir or cfg.out_dir)
    _setup(out)
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    model = build_encoder(cfg.dim, cfg.lora_r, cfg.lora_alpha, cfg.lora_dropout)
    data = teacher_features(cfg, model, out)
    feats = torch.cat([data["train"], data["train_flip"]])
    labels = torch.from_numpy(np.concatenate([data["train_y"], data["train_y"]]))
    anchors = torch.nn.Parameter(torch.randn(NUM_CLASSES, cfg.dim) * 0.1)
    params = [p for p in model.parameters() if p.requires_grad] + [anchors]
    opt = torch.optim.AdamW(params, lr=cfg.lr, weight_decay=cfg.weight_decay)
    weights = class_weights_from_labels(labels, NUM_CLASSES)
    ckpt = out / "last.pt"
    start = 0
    if resume and ckpt.is_file():
        ck = load_checkpoint(ckpt, model)
        anchors.data.copy_(ck["extra"]["anchors"])
        opt.load_state_dict(ck["opt"])
        start = ck["epoch"] + 1
        log.info("resumed from %s at epoch %d", ckpt, start)
    steps = len(labels) // cfg.batch_size
    sched = one_cycle_schedule(opt, cfg.lr, steps, cfg.epochs, start)
    enc = base_encoder(model)
    for epoch in range(start, cfg.epochs):
        enc.train()
        enc.backbone.eval()  # BatchNorm keeps its ImageNet statistics (LoRA adapts the convs only)
        perm = torch.from_numpy(rng.permutation(len(labels)))
        t0, tot = time.time(), 0.0
        for s in range(steps):
            idx = perm[s * cfg.batch_size : (s + 1) * cfg.batch_size]
            z = enc.tail_embedding(feats[idx].float())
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
            if s % 20 == 0:
                log.info(
                    "epoch %d step %d/%d loss %.4f (%.2fs/step)",
                    epoch,
                    s,
                    steps,
                    float(loss),
                    (time.time() - t0) / (s + 1),
                )
        val_emb = embed_features(model, data["val"])
        train_emb = embed_features(model, data["train"][::3])
        _, metrics = prototype_eval(train_emb, data["train_y"][::3], val_emb, data["val_y"])
        log.info(
            "epoch %d done loss %.4f val macroF1 %.4f %s (%.0fs)",
            epoch,
            tot / max(steps, 1),
            metrics["macro_f1"],
            {k: v["f1"] for k, v in metrics["per_class"].items()},
            time.time() - t0,
        )
        save_checkpoint(ckpt, model, {"anchors": anchors.detach()}, opt, epoch)
    finish(cfg, model, data, out)
    return 0


def finish(cfg: TrainClassifierConfig, model, data: dict, out: Path) -> dict:
    """Final prototypes on all training crops, calibration on validation, report and export."""
    train_emb = embed_features(model, data["train"])
    val_emb = embed_features(model, data["val"])
    protos, metrics = prototype_eval(train_emb, data["train_y"], val_emb, data["val_y"])
    threshold, temperature = calibrate(protos, val_emb, data["val_y"], cfg.unknown_percentile)
    from perception.classification.prototypes import PrototypeClassifier
    from perception.types import CLASS_NAMES
    from training.classifier_metrics import per_class_f1

    pred_open = PrototypeClassifier(protos, CLASS_NAMES, threshold).predict_indices(val_emb)
    report = {
        "rgb_val_closed_set": metrics,
        "rgb_val_open_set": per_class_f1(data["val_y"], pred_open),
        "unknown_threshold": threshold,
        "temperature": temperature,
        "n_train": int(len(data["train_y"])),
        "n_val": int(len(data["val_y"])),
    }
    (out / "report.json").write_text(json.dumps(report, indent=2))
    log.info("final: %s", json.dumps(report))
    np.save(out / "prototypes.npy", protos)
    export_all(
        model,
        protos,
        threshold,
        temperature,
        Path(cfg.export_encoder),
        Path(cfg.export_prototypes),
        cfg.crop_size,
        {"report": report},
    )
    return report
