"""CLIP plug-in path on a tiny random-init open_clip model (plug-in venv only: `make test-plugins`)."""

import numpy as np
import pytest
import torch

from app.errors import InputError
from perception.classification.clip_adapter import (
    ClipEncoder,
    add_visual_lora,
    clip_prototypes,
    load_clip,
    merge_lora,
)
from perception.classification.prototypes import PrototypeClassifier
from perception.types import CLASS_NAMES

# open_clip is imported inside the tests: it exists only in the plug-in venv.
pytestmark = pytest.mark.plugins


def _tiny_clip():
    from open_clip.model import CLIP, CLIPTextCfg, CLIPVisionCfg

    torch.manual_seed(0)
    vision = CLIPVisionCfg(layers=2, width=32, head_width=16, patch_size=8, image_size=32)
    text = CLIPTextCfg(context_length=8, vocab_size=64, width=32, heads=2, layers=1)
    return CLIP(embed_dim=16, vision_cfg=vision, text_cfg=text).eval()


def _crops(rng, value, n):
    return [np.clip(rng.normal(value, 10, (32, 32, 3)), 0, 255).astype(np.uint8) for _ in range(n)]


def test_lora_targets_visual_out_proj_and_c_proj_and_merge():
    model = _tiny_clip()
    params = add_visual_lora(model, r=8, alpha=32)
    assert len(params) == 2 * 2 * 2  # (A, B) x (out_proj, c_proj) x 2 blocks
    enc = ClipEncoder(model)
    rng = np.random.default_rng(0)
    crops = _crops(rng, 100, 4)
    x = enc.tensor(crops)
    before = enc._forward(x).detach()
    opt = torch.optim.SGD(params, lr=1.0)
    target = torch.nn.functional.normalize(torch.ones(1, enc.dim), dim=1)
    for _ in range(5):
        loss = -(enc._forward(x) * target).sum()
        opt.zero_grad()
        loss.backward()
        opt.step()
    adapted = enc._forward(x).detach()
    assert (adapted - before).abs().max() > 1e-3
    merge_lora(model)
    torch.testing.assert_close(enc._forward(x).detach(), adapted, atol=1e-5, rtol=1e-4)


def test_prototypes_and_classification():
    enc = ClipEncoder(_tiny_clip())
    rng = np.random.default_rng(1)
    crops, labels = [], []
    for c, v in enumerate((20, 90, 160, 230)):
        crops += _crops(rng, v, 6)
        labels += [c] * 6
    protos = clip_prototypes(enc, crops, np.array(labels), 4)
    assert protos.shape == (4, enc.dim)
    np.testing.assert_allclose(np.linalg.norm(protos, axis=1), 1.0, atol=1e-5)
    res = PrototypeClassifier(protos, CLASS_NAMES).classify(enc.embed(crops))
    assert len(res) == 24 and all(r.label in CLASS_NAMES for r in res)


def test_missing_checkpoint_is_a_clear_error(tmp_path):
    with pytest.raises(InputError, match="nope.pt: CLIP checkpoint not found"):
        load_clip("ViT-B-32", tmp_path / "nope.pt")
