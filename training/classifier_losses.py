"""Losses for the embedding encoders (thesis 3.2.3, eq. 3.2-3.12).

All embeddings passed in are L2-normalised rows.
"""

from __future__ import annotations

import torch
import torch.nn.functional as F


def clip_loss(z_teacher: torch.Tensor, z_student: torch.Tensor, logit_scale: torch.Tensor) -> torch.Tensor:
    """Symmetric contrastive loss between matched teacher/student pairs (eq. 3.2-3.5: L_row + L_col)."""
    s = logit_scale * z_teacher @ z_student.T
    target = torch.arange(s.shape[0], device=s.device)
    return F.cross_entropy(s, target) + F.cross_entropy(s.T, target)


def relational_kl(
    z_teacher: torch.Tensor,
    z_student: torch.Tensor,
    temperature: float,
    logit_scale: float | torch.Tensor = 1.0,
) -> torch.Tensor:
    """KL between teacher-teacher and student-teacher similarity distributions (eq. 3.6-3.8).

    The similarities are ``logit_scale * cos / temperature``. With CLIP the similarities are its logits
    (cosine x ~100), so the thesis's temperature 4 acts on a range of +-25; on bare cosines (scale 1) the
    same temperature leaves both distributions nearly uniform and the term carries almost no signal.
    """
    p_log = F.log_softmax(logit_scale * (z_teacher @ z_teacher.T) / temperature, dim=1)
    q_log = F.log_softmax(logit_scale * (z_student @ z_teacher.T) / temperature, dim=1)
    kl = F.kl_div(q_log, p_log, log_target=True, reduction="batchmean")
    return temperature**2 * kl


def focal_loss(
    logits: torch.Tensor, labels: torch.Tensor, gamma: float, class_weights: torch.Tensor | None = None
) -> torch.Tensor:
    """Class-weighted focal loss (eq. 3.9-3.10); gamma 0 is weighted cross-entropy."""
    ce = F.cross_entropy(logits, labels, reduction="none")
    pt = torch.exp(-ce)
    w = class_weights[labels] if class_weights is not None else 1.0
    return ((1.0 - pt) ** gamma * w * ce).mean()


def supcon_loss(z: torch.Tensor, labels: torch.Tensor, temperature: float) -> torch.Tensor:
    """Supervised contrastive loss (eq. 3.11), averaged over anchors that have a positive."""
    n = z.shape[0]
    sim = z @ z.T / temperature
    eye = torch.eye(n, dtype=torch.bool, device=z.device)
    sim = sim.masked_fill(eye, float("-inf"))
    log_prob = sim - torch.logsumexp(sim, dim=1, keepdim=True)
    pos = (labels[:, None] == labels[None, :]) & ~eye
    n_pos = pos.sum(dim=1)
    has = n_pos > 0
    if not has.any():
        return z.sum() * 0.0
    mean_log_pos = torch.where(pos, log_prob, torch.zeros_like(log_prob)).sum(dim=1)[has] / n_pos[has]
    return -mean_log_pos.mean()


def cosine_logits(z: torch.Tensor, anchors: torch.Tensor, scale: float | torch.Tensor) -> torch.Tensor:
    """Scaled cosine similarity to class anchors (learned weights or fixed prototypes)."""
    return scale * z @ F.normalize(anchors, dim=1).T


def teacher_loss(
    z: torch.Tensor,
    labels: torch.Tensor,
    anchors: torch.Tensor,
    class_weights: torch.Tensor | None,
    *,
    logit_scale: float,
    focal_gamma: float,
    supcon_weight: float,
    supcon_temperature: float,
) -> torch.Tensor:
    """The RGB teacher's objective (thesis table 3.2, "LoRA"): focal loss on the cosine logits to the
    class anchors, plus ``supcon_weight`` x the supervised contrastive term (none at 0)."""
    loss = focal_loss(cosine_logits(z, anchors, logit_scale), labels, focal_gamma, class_weights)
    if supcon_weight > 0:
        loss = loss + supcon_weight * supcon_loss(z, labels, supcon_temperature)
    return loss


def class_weights_from_labels(labels: torch.Tensor, num_classes: int) -> torch.Tensor:
    """Inverse-frequency class weights normalised to mean 1 (counter the imbalance toward drones)."""
    counts = torch.bincount(labels, minlength=num_classes).float().clamp(min=1.0)
    w = counts.sum() / counts
    return w / w.mean()
