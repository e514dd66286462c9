"""Shared parts of the teacher and student trainers: cached frozen features, embedding, prototype
evaluation, calibration, checkpoints and export."""

from __future__ import annotations

import json
import logging
from pathlib import Path

import numpy as np
import torch
from pydantic import Field
from torch import nn

from common.config_loading import StrictModel
from perception.classification.prototypes import PrototypeClassifier, build_prototypes
from perception.types import CLASS_NAMES
from training.classifier_metrics import per_class_f1
from training.classifier_model import base_encoder, export_onnx, merged_encoder


class EncoderTrainConfig(StrictModel):
    """Settings shared by the RGB teacher and the IR student: data cache, encoder, LoRA, optimiser,
    calibration and export. Each command's config adds its own loss and schedule settings."""

    out_dir: str = Field(
        "work/classifier/teacher",
        description="run folder: checkpoint (last.pt), train.log, report.json, prototypes and feature caches",
    )
    cache: str = Field(
        "work/classifier/cache_96_s5.npz",
        description="npz of the real clips' labelled crops (RGB, pseudo-IR, IR; split by clip)",
    )
    crop_size: int = Field(
        96, description="crop side in pixels: the cached crops and the exported encoder's input"
    )
    dim: int = Field(128, description="embedding width of the encoder's head (and of its prototypes)")
    lora_r: int = Field(8, description="LoRA rank of the adapted convolutions (LoRA encoders only)")
    lora_alpha: int = Field(32, description="LoRA scaling alpha (the update is scaled by alpha / r)")
    lora_dropout: float = Field(0.0, description="dropout on the LoRA adapters' input (fraction)")
    lr: float = Field(5e-4, description="peak learning rate of the one-cycle schedule (AdamW)")
    weight_decay: float = Field(0.01, description="AdamW weight decay")
    epochs: int = Field(4, description="training epochs (passes over the training crops)")
    focal_gamma: float = Field(2.0, description="focusing exponent of the focal loss (0: cross-entropy)")
    supcon_temperature: float = Field(
        0.2, description="temperature of the supervised contrastive loss on the embeddings"
    )
    unknown_percentile: float = Field(
        2.0,
        ge=0.0,
        le=50.0,
        description="unknown threshold: this percentile (%) of the validation crops' best prototype cosine",
    )
    threads: int = Field(1, description="torch CPU threads")
    seed: int = Field(0, description="seed of torch and of the batch shuffling")
    export_encoder: str | None = Field(
        "models/classifier/rgb_encoder.onnx",
        description="ONNX encoder written at the end (None: not exported)",
    )
    export_prototypes: str | None = Field(
        "models/classifier/prototypes_rgb.npz",
        description="prototype file (with threshold and temperature) written at the end (None: not exported)",
    )


log = logging.getLogger(__name__)
NUM_CLASSES = len(CLASS_NAMES)


def images_to_tensor(images: np.ndarray) -> torch.Tensor:
    """N x S x S x 3 uint8 BGR -> N x 3 x S x S float RGB in [0, 1]."""
    return torch.from_numpy(np.ascontiguousarray(images[..., ::-1])).permute(0, 3, 1, 2).float() / 255.0


@torch.no_grad()
def frozen_features(
    model: nn.Module, images: np.ndarray, flip: bool = False, batch: int = 256
) -> torch.Tensor:
    """Frozen-block features of ``images`` (float16, cached by the callers)."""
    enc = base_encoder(model).eval()
    out = []
    for i in range(0, len(images), batch):
        x = images_to_tensor(images[i : i + batch])
        if flip:
            x = torch.flip(x, dims=[3])
        out.append(enc.frozen_features(x).half())
    return torch.cat(out) if out else torch.zeros(0)


def cached_features(model: nn.Module, images: np.ndarray, path: Path, flip: bool = False) -> torch.Tensor:
    """Load ``path`` if it matches ``images`` in count, else compute and save it."""
    if path.is_file():
        feats = torch.load(path, weights_only=True)
        if feats.shape[0] == len(images):
            return feats
    feats = frozen_features(model, images, flip)
    torch.save(feats, path)
    log.info("cached %s: %s", path.name, tuple(feats.shape))
    return feats


@torch.no_grad()
def embed_features(model: nn.Module, feats: torch.Tensor, batch: int = 512) -> np.ndarray:
    """Embeddings of cached features in eval mode."""
    enc = base_encoder(model)
    was = enc.training
    enc.eval()
    out = [enc.tail_embedding(feats[i : i + batch].float()).numpy() for i in range(0, len(feats), batch)]
    enc.train(was)
    return np.concatenate(out) if out else np.zeros((0, enc.dim), np.float32)


def prototype_eval(
    train_emb: np.ndarray, train_y: np.ndarray, val_emb: np.ndarray, val_y: np.ndarray
) -> tuple[np.ndarray, dict]:
    """Prototypes from the training embeddings and per-crop metrics on validation (no unknowns)."""
    protos = build_prototypes(train_emb, train_y, NUM_CLASSES)
    pred = PrototypeClassifier(protos, CLASS_NAMES).predict_indices(val_emb)
    return protos, per_class_f1(val_y, pred)


def trainable_state(model: nn.Module) -> dict[str, torch.Tensor]:
    """The trainable tensors (LoRA, head) of a model, for small checkpoints."""
    names = {n for n, p in model.named_parameters() if p.requires_grad}
    return {k: v.detach().clone() for k, v in model.state_dict().items() if k in names}


def save_checkpoint(path: Path, model: nn.Module, extra: dict[str, torch.Tensor], opt, epoch: int) -> None:
    tmp = path.with_suffix(".tmp")
    torch.save(
        {"model": trainable_state(model), "extra": extra, "opt": opt.state_dict(), "epoch": epoch}, tmp
    )
    tmp.replace(path)


def load_checkpoint(path: Path, model: nn.Module) -> dict:
    ck = torch.load(path, weights_only=True)  # tensors + plain values: no pickled code
    missing = model.load_state_dict(ck["model"], strict=False)
    if missing.unexpected_keys:
        raise RuntimeError(f"{path}: unexpected keys {missing.unexpected_keys[:3]}")
    return ck


def export_all(
    model: nn.Module,
    protos: np.ndarray,
    threshold: float,
    temperature: float,
    encoder_path: Path,
    proto_path: Path,
    size: int,
    meta: dict,
) -> None:
    """Merged ONNX encoder + prototype file (+ a JSON sidecar with the calibration and metrics)."""
    export_onnx(merged_encoder(model), encoder_path, size)
    PrototypeClassifier(protos, CLASS_NAMES, threshold, temperature).save(proto_path, crop_size=size)
    sidecar = {
        "class_names": list(CLASS_NAMES),
        "unknown_threshold": threshold,
        "temperature": temperature,
        "crop_size": size,
        **meta,
    }
    proto_path.with_suffix(".json").write_text(json.dumps(sidecar, indent=2))


def one_cycle_schedule(opt, max_lr: float, steps_per_epoch: int, epochs: int, start_epoch: int = 0):
    """The trainers' one-cycle learning-rate schedule (10 % warm-up), advanced past ``start_epoch``
    epochs so a resumed run continues the curve where it stopped."""
    sched = torch.optim.lr_scheduler.OneCycleLR(
        opt, max_lr=max_lr, total_steps=max(1, steps_per_epoch * epochs), pct_start=0.1
    )
    for _ in range(start_epoch * steps_per_epoch):
        sched.step()
    return sched
