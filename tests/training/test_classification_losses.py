import torch
import torch.nn.functional as F

from training.classifier_losses import (
    class_weights_from_labels,
    clip_loss,
    focal_loss,
    relational_kl,
    supcon_loss,
)


def _unit(n, d, seed):
    g = torch.Generator().manual_seed(seed)
    return F.normalize(torch.randn(n, d, generator=g), dim=1)


def test_clip_loss_prefers_matched_pairs():
    zt = _unit(16, 32, 0)
    matched = clip_loss(zt, zt, torch.tensor(10.0))
    shuffled = clip_loss(
        zt, zt[torch.randperm(16, generator=torch.Generator().manual_seed(1))], torch.tensor(10.0)
    )
    assert matched < 0.1 < shuffled


def test_relational_kl_zero_when_student_matches_teacher():
    zt = _unit(12, 16, 2)
    assert relational_kl(zt, zt, 4.0).abs() < 1e-5
    assert relational_kl(zt, _unit(12, 16, 3), 4.0) > 1e-3


def test_supcon_lower_for_clustered_classes():
    labels = torch.arange(4).repeat_interleave(8)
    centres = _unit(4, 16, 4)
    clustered = F.normalize(centres[labels] + 0.05 * _unit(32, 16, 5), dim=1)
    assert supcon_loss(clustered, labels, 0.2) < supcon_loss(_unit(32, 16, 6), labels, 0.2)
    # no positives at all: zero, not NaN
    assert supcon_loss(_unit(4, 16, 7), torch.arange(4), 0.2) == 0.0


def test_focal_reduces_to_weighted_ce_and_downweights_easy():
    logits = torch.tensor([[5.0, 0.0], [0.0, 0.1]])
    y = torch.tensor([0, 0])
    ce = F.cross_entropy(logits, y)
    assert torch.isclose(focal_loss(logits, y, 0.0), ce)
    assert focal_loss(logits, y, 2.0) < ce
    w = class_weights_from_labels(torch.tensor([0, 0, 0, 1]), 2)
    assert w[1] > w[0] and torch.isclose(w.mean(), torch.tensor(1.0))
