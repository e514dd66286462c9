"""``eyeinsky train distill``: the IR student, by cross-modal distillation from the RGB teacher.

Joint loss (thesis eq. 3.12):
``lambda_clip * L_CLIP + lambda_kl * L_kl + lambda_focal * L_focal + lambda_supcon * L_SupCon``.
The CLIP and relational-KL terms need pairs: a real RGB crop (teacher, frozen) and its pseudo-IR
version (student). The focal and SupCon terms use every labelled IR-like crop: the pseudo-IR crops and
the real IR crops. The focal logits are cosines to the teacher's RGB prototypes (fixed, as the thesis's
class text embeddings are). ``mode: supervised`` trains the same student with the supervised terms
only (learned class anchors, no teacher): the undistilled baseline of the comparison (thesis table 4.1).
"""

from __future__ import annotations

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
    cached_features,
    embed_features,
    export_all,
    frozen_features,
    load_checkpoint,
    one_cycle_schedule,
    prototype_eval,
    save_checkpoint,
)
from training.classifier_data import load_real_cache, load_sim_cache
from training.classifier_losses import (
    class_weights_from_labels,
    clip_loss,
    cosine_logits,
    focal_loss,
    relational_kl,
    supcon_loss,
)
from training.classifier_metrics import per_class_f1
from training.classifier_model import base_encoder, build_encoder
from training.classifier_train import TrainClassifierConfig, _setup
from training.prototype_calibration import calibrate

log = logging.getLogger(__name__)


class DistillConfig(EncoderTrainConfig):
    """Student training settings (configs/train/distill_flip.yaml). Loss weights start from table 3.2."""

    mode: Literal["distill", "supervised"] = Field(
        "distill",
        description=(
            "distill: cross-modal distillation from the RGB teacher (+ focal, SupCon); "
            "supervised: the focal and SupCon terms only, no teacher (the undistilled baseline)"
        ),
    )
    out_dir: str = Field(
        "work/classifier/student",
        description="run folder: checkpoint (last.pt), train.log, report.json and prototypes",
    )
    teacher_config: str = Field(
        "configs/train/classifier.yaml",
        description="the teacher's training config (its encoder shape: dim and LoRA settings); distill mode",
    )
    teacher_dir: str = Field(
        "work/classifier/teacher",
        description="the teacher's run folder (last.pt, prototypes.npy, RGB feature caches); distill mode",
    )
    feature_dir: str = Field(
        "work/classifier/ir_features",
        description="cache of the student's frozen-block features of the IR and pseudo-IR crops (both modes)",
    )
    flip_augment: bool = Field(False, description="also train on mirrored crops (doubles the feature cache)")
    sim_cache: str | None = Field(
        None,
        description=(
            "paired simulator RGB/thermal crops (classifier_data.build_sim_cache) added to the "
            "pseudo-IR pairs (None: real crops only)"
        ),
    )
    paired_batch: int = Field(64, description="pseudo-IR crops (paired with teacher embeddings) per step")
    ir_batch: int = Field(64, description="real IR crops per step; an epoch is one pass over them")
    epochs: int = Field(2, description="training epochs (passes over the real IR training crops)")
    lambda_clip: float = Field(0.5, description="weight of the CLIP contrastive term (teacher vs student)")
    lambda_kl: float = Field(1.0, description="weight of the relational KL distillation term")
    lambda_focal: float = Field(0.3, description="weight of the focal classification term")
    lambda_supcon: float = Field(0.1, description="weight of the supervised contrastive term (0: off)")
    focal_gamma: float = Field(0.0, description="focusing exponent of the focal loss (0: cross-entropy)")
    focal_logit_scale: float = Field(14.0, description="scale of the cosine logits of the focal loss")
    kd_temperature: float = Field(4.0, description="softmax temperature of the relational KL term")
    # "cosine" was the first run; "clip_logits" matches the thesis, where CLIP's own logits are distilled.
    kd_logits: Literal["cosine", "clip_logits"] = Field(
        "cosine",
        description=(
            "what the KL term compares: bare cosines, or cosines x the learned CLIP logit scale "
            "(see classifier_losses.relational_kl)"
        ),
    )
    # The first run kept the anchors fixed, like the thesis's text embeddings.
    learn_anchors: bool = Field(
        False,
        description="distill mode: let the focal-loss anchors (started at the teacher's RGB prototypes) move",
    )
    export_encoder: str | None = Field(
        "models/classifier/ir_encoder.onnx",
        description="ONNX IR encoder written at the end (None: not exported)",
    )
    export_prototypes: str | None = Field(
        "models/classifier/prototypes_ir.npz",
        description="IR prototype file (with threshold and temperature) written at the end (None: no export)",
    )


def load_teacher(cfg: DistillConfig):
    """The trained RGB teacher (frozen) and its RGB prototypes."""
    tcfg = load_yaml_model(cfg.teacher_config, TrainClassifierConfig)
    teacher = build_encoder(tcfg.dim, tcfg.lora_r, tcfg.lora_alpha, tcfg.lora_dropout)
    tdir = Path(cfg.teacher_dir)
    load_checkpoint(tdir / "last.pt", teacher)
    teacher.eval()
    for p in teacher.parameters():
        p.requires_grad_(False)
    protos = np.load(tdir / "prototypes.npy")
    return teacher, protos


def student_data(cfg: DistillConfig, student, teacher) -> dict:
    """Cached features: pseudo-IR (paired with teacher embeddings of the RGB crop), real IR, val sets."""
    sets = load_real_cache(Path(cfg.cache))
    tdir = Path(cfg.teacher_dir)
    fdir = Path(cfg.feature_dir)
    fdir.mkdir(parents=True, exist_ok=True)
    pir, ir, ir_val = sets["pir_train"], sets["ir_train"], sets["ir_val"]
    pir_f = [cached_features(student, pir.images, fdir / "feat_pir_train.pt")]
    ir_f = [cached_features(student, ir.images, fdir / "feat_ir_train.pt")]
    if cfg.flip_augment:
        pir_f.append(cached_features(student, pir.images, fdir / "feat_pir_train_flip.pt", flip=True))
        ir_f.append(cached_features(student, ir.images, fdir / "feat_ir_train_flip.pt", flip=True))
    copies = len(pir_f)
    d = {
        "pir": torch.cat(pir_f),
        "pir_y": np.concatenate([pir.labels] * copies),
        "ir": torch.cat(ir_f),
        "ir_y": np.concatenate([ir.labels] * copies),
        "ir_val": cached_features(student, ir_val.images, fdir / "feat_ir_val.pt"),
        "ir_val_y": ir_val.labels,
    }
    d["ir_train_plain"] = d["ir"][: len(ir)]
    d["ir_train_plain_y"] = ir.labels
    sim = load_sim_cache(Path(cfg.sim_cache)) if cfg.sim_cache else None
    if sim is not None:
        log.info("simulator pairs: %d", len(sim))
        d["pir"] = torch.cat([d["pir"], cached_features(student, sim.images, fdir / "feat_sim_thermal.pt")])
        d["pir_y"] = np.concatenate([d["pir_y"], sim.labels])
    if teacher is not None:
        # Teacher embeddings of the RGB crops the pseudo-IR crops were made from (plain + flipped).
        names = ["feat_rgb_train.pt", "feat_rgb_train_flip.pt"][:copies]
        rgb_feats = torch.cat([torch.load(tdir / n, weights_only=True) for n in names])
        if rgb_feats.shape[0] != copies * len(pir):
            raise RuntimeError(
                "teacher feature cache does not match the pseudo-IR crops; retrain the teacher"
            )
        if sim is not None:
            rgb_feats = torch.cat([rgb_feats, frozen_features(teacher, sim.paired)])
        d["teacher_emb"] = torch.from_numpy(embed_features(teacher, rgb_feats))
    return d


def evaluate_ir(model, d: dict) -> tuple[np.ndarray, dict, np.ndarray]:
    """IR prototypes from real IR training crops; per-crop metrics on the real IR validation clips."""
    train_emb = embed_features(model, d["ir_train_plain"])
    val_emb = embed_features(model, d["ir_val"])
    protos, metrics = prototype_eval(train_emb, d["ir_train_plain_y"], val_emb, d["ir_val_y"])
    return protos, metrics, val_emb


def run(config_path: str | None, resume: bool = True, out_dir: str | None = None) -> int:
    cfg = load_yaml_model(config_path, DistillConfig) if config_path else DistillConfig()
    out = Path(out_dir or cfg.out_dir)
    _setup(out)
    torch.set_num_threads(cfg.threads)
    torch.manual_seed(cfg.seed)
    rng = np.random.default_rng(cfg.seed)
    distill = cfg.mode == "distill"
    teacher, t_protos = load_teacher(cfg) if distill else (None, None)
    student = build_encoder(cfg.dim, cfg.lora_r, cfg.lora_alpha, cfg.lora_dropout)
    d = student_data(cfg, student, teacher)
    if distill:
        _, tm, _ = evaluate_ir(teacher, d)
        log.info("teacher on real IR (IR prototypes): macroF1 %.4f", tm["macro_f1"])
    pir_y, ir_y = torch.from_numpy(d["pir_y"]), torch.from_numpy(d["ir_y"])
    weights = class_weights_from_labels(torch.cat([pir_y, ir_y]), NUM_CLASSES)
    logit_scale = torch.nn.Parameter(torch.tensor(np.log(1 / 0.07), dtype=torch.float32))
    if distill:
        anchors = torch.nn.Parameter(torch.from_numpy(t_protos).float(), requires_grad=cfg.learn_anchors)
    else:
        anchors = torch.nn.Parameter(torch.randn(NUM_CLASSES, cfg.dim) * 0.1)
    params = [p for p in student.parameters() if p.requires_grad] + [logit_scale]
    if not distill or cfg.learn_anchors:
        params.append(anchors)
    opt = torch.optim.AdamW(params, lr=cfg.lr, weight_decay=cfg.weight_decay)
    ckpt = out / "last.pt"
    start = 0
    if resume and ckpt.is_file():
        ck = load_checkpoint(ckpt, student)
        anchors.data.copy_(ck["extra"]["anchors"])
        logit_scale.data.copy_(ck["extra"]["logit_scale"])
        opt.load_state_dict(ck["opt"])
        start = ck["epoch"] + 1
        log.info("resumed from %s at epoch %d", ckpt, start)
    # One epoch = one pass over the real IR crops (plain orientation count).
    steps = len(d["ir_train_plain_y"]) // cfg.ir_batch
    sched = one_cycle_schedule(opt, cfg.lr, steps, cfg.epochs, start)
    enc = base_encoder(student)
    for epoch in range(start, cfg.epochs):
        enc.train()
        enc.backbone.eval()
        pperm = torch.from_numpy(rng.permutation(len(pir_y)))
        iperm = torch.from_numpy(rng.permutation(len(ir_y)))
        t0, tot = time.time(), {}
        for s in range(steps):
            pi = pperm[(s * cfg.paired_batch) % len(pperm) :][: cfg.paired_batch]
            ii = iperm[s * cfg.ir_batch : (s + 1) * cfg.ir_batch]
            z = enc.tail_embedding(torch.cat([d["pir"][pi], d["ir"][ii]]).float())
            y = torch.cat([pir_y[pi], ir_y[ii]])
            terms = {
                "focal": cfg.lambda_focal
                * focal_loss(cosine_logits(z, anchors, cfg.focal_logit_scale), y, cfg.focal_gamma, weights)
            }
            if cfg.lambda_supcon > 0:
                terms["supcon"] = cfg.lambda_supcon * supcon_loss(z, y, cfg.supcon_temperature)
            if distill:
                zs, zt = z[: len(pi)], d["teacher_emb"][pi]
                terms["clip"] = cfg.lambda_clip * clip_loss(zt, zs, logit_scale.exp().clamp(max=100.0))
                kd_scale = 1.0
                if cfg.kd_logits == "clip_logits":
                    kd_scale = logit_scale.exp().clamp(max=100.0).detach()
                terms["kl"] = cfg.lambda_kl * relational_kl(zt, zs, cfg.kd_temperature, kd_scale)
            loss = sum(terms.values())
            opt.zero_grad()
            loss.backward()
            opt.step()
            sched.step()
            for k, v in terms.items():
                tot[k] = tot.get(k, 0.0) + v.item() / steps
            if s % 20 == 0:
                log.info(
                    "epoch %d step %d/%d loss %.4f %s (%.2fs/step)",
                    epoch,
                    s,
                    steps,
                    loss.item(),
                    {k: round(v.item(), 4) for k, v in terms.items()},
                    (time.time() - t0) / (s + 1),
                )
        _, metrics, _ = evaluate_ir(student, d)
        log.info(
            "epoch %d done %s IR val macroF1 %.4f %s (%.0fs)",
            epoch,
            {k: round(v, 4) for k, v in tot.items()},
            metrics["macro_f1"],
            {k: v["f1"] for k, v in metrics["per_class"].items()},
            time.time() - t0,
        )
        save_checkpoint(
            ckpt, student, {"anchors": anchors.detach(), "logit_scale": logit_scale.detach()}, opt, epoch
        )
    finish(cfg, student, teacher, d, out)
    return 0


def finish(cfg: DistillConfig, student, teacher, d: dict, out: Path) -> dict:
    """IR prototypes, calibration on IR validation, report (incl. the teacher-only row) and export."""
    protos, metrics, val_emb = evaluate_ir(student, d)
    threshold, temperature = calibrate(protos, val_emb, d["ir_val_y"], cfg.unknown_percentile)
    pred_open = PrototypeClassifier(protos, CLASS_NAMES, threshold).predict_indices(val_emb)
    report = {
        "mode": cfg.mode,
        "ir_val_closed_set": metrics,
        "ir_val_open_set": per_class_f1(d["ir_val_y"], pred_open),
        "unknown_threshold": threshold,
        "temperature": temperature,
        "n_ir_train": int(len(d["ir_train_plain_y"])),
        "n_paired_train": int(len(d["pir_y"])),
        "n_ir_val": int(len(d["ir_val_y"])),
    }
    if teacher is not None:
        _, tm, _ = evaluate_ir(teacher, d)
        report["teacher_on_ir_val_ir_prototypes"] = tm
        t_rgb = PrototypeClassifier(np.load(Path(cfg.teacher_dir) / "prototypes.npy"), CLASS_NAMES)
        report["teacher_on_ir_val_rgb_prototypes"] = per_class_f1(
            d["ir_val_y"], t_rgb.predict_indices(embed_features(teacher, d["ir_val"]))
        )
    (out / "report.json").write_text(json.dumps(report, indent=2))
    log.info("final: %s", json.dumps(report))
    np.save(out / "prototypes.npy", protos)
    if cfg.export_encoder and cfg.export_prototypes:
        export_all(
            student,
            protos,
            threshold,
            temperature,
            Path(cfg.export_encoder),
            Path(cfg.export_prototypes),
            cfg.crop_size,
            {"report": report},
        )
    return report
