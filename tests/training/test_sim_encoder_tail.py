"""The simulated camera's encoder with a trained backbone tail (training/sim_encoder_model.py and the
trainer's cache, resume and export in training/sim_encoder_train.py)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("onnxruntime")

import torch  # noqa: E402

from training import sim_encoder_train  # noqa: E402
from training.sim_encoder_model import SimCropEncoder, front_features  # noqa: E402


def _crops(n: int, seed: int = 0) -> np.ndarray:
    """Two kinds of synthetic crops: a bright square or a dark bar on a noisy grey sky."""
    rng = np.random.default_rng(seed)
    out = rng.integers(90, 140, size=(n, 96, 96, 3), dtype=np.uint8)
    for i in range(n):
        if i % 2:
            out[i, 40:56, 40:56] = 250
        else:
            out[i, 44:52, 20:76] = 10
    return out


def test_only_the_tail_and_head_train_and_batchnorm_keeps_its_imagenet_statistics():
    model = SimCropEncoder(dim=16, hidden=32, tail_blocks=2)
    frozen = {n for n, p in model.backbone.named_parameters() if not p.requires_grad}
    trained = {n for n, p in model.backbone.named_parameters() if p.requires_grad}
    assert all(n.startswith(("_blocks.14.", "_blocks.15.", "_conv_head", "_bn1")) for n in trained)
    assert "_conv_stem.weight" in frozen and "_blocks.13._project_conv.weight" in frozen
    bn = model.backbone._blocks[15]._bn1
    before = bn.running_mean.clone()
    model.train()
    assert model.head.training and not bn.training
    x = torch.from_numpy(_crops(4)).permute(0, 3, 1, 2).float() / 255
    model.embed_front(model.front(x)).sum().backward()
    assert torch.equal(bn.running_mean, before)
    assert model.backbone._blocks[15]._project_conv.weight.grad is not None
    assert model.backbone._blocks[13]._project_conv.weight.grad is None


def test_the_front_cache_resumes_from_its_partial_file_and_matches_a_fresh_pass(tmp_path):
    model = SimCropEncoder(dim=16, hidden=0, tail_blocks=5)
    images = _crops(10)
    full = front_features(model, images, tmp_path / "a.pt", batch=4)
    assert full.shape == (10, 112, 6, 6) and full.dtype == torch.float16
    # An interrupted pass: the first batch done, then the rest resumed.
    torch.save(full[:4], tmp_path / "b.part.pt")
    resumed = front_features(model, images, tmp_path / "b.pt", batch=4)
    assert torch.equal(resumed, full)
    assert not (tmp_path / "b.part.pt").exists() and (tmp_path / "b.pt").is_file()
    flipped = front_features(model, images, tmp_path / "c.pt", batch=4, flip=True)
    assert not torch.equal(flipped, full)


def test_the_exported_onnx_encoder_matches_the_torch_model_on_crops(tmp_path):
    import onnxruntime as ort

    from training.classifier_model import export_onnx

    torch.manual_seed(0)
    model = SimCropEncoder(dim=16, hidden=32, tail_blocks=3)
    with torch.no_grad():  # a tail that differs from ImageNet's, as after training
        for p in model.tail_parameters():
            p.add_(0.01 * torch.randn_like(p))
    model.eval()
    path = export_onnx(model, tmp_path / "enc.onnx", 96)
    x = torch.from_numpy(_crops(3)[..., ::-1].copy()).permute(0, 3, 1, 2).float() / 255
    with torch.no_grad():
        want = model(x).numpy()
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    (got,) = sess.run(None, {"crops": x.numpy()})
    assert got.shape == (3, 16)
    np.testing.assert_allclose(got, want, atol=1e-4)


def _tiny_data(cfg):
    y = np.arange(24) % 4
    d = {
        "rgb": _crops(24, 1),
        "thermal": _crops(24, 2)[..., 0],
        "y": y,
        "size_px": np.full(24, 20.0, np.float32),
        "part": np.zeros(24, np.int64),
    }
    return d, {k: v[:12] for k, v in d.items()}


class _Interrupted(Exception):
    pass


def _run(monkeypatch, tmp_path, out: str, epochs: int = 3, stop_after: int | None = None) -> dict:
    cfg = tmp_path / f"cfg_{out}.yaml"
    cfg.write_text(
        "\n".join(
            [
                f"out_dir: {tmp_path / out}",
                "tail_blocks: 1",
                "flip_augment: true",
                "dim: 16",
                "hidden: 16",
                "head_dropout: 0.0",
                "batch_size: 8",
                f"epochs: {epochs}",
                "threads: 1",
                "prototype_k: 1",
                f"export_encoder: {tmp_path / out / 'enc.onnx'}",
                f"export_prototypes: {tmp_path / out / 'p_rgb.npz'}",
                f"export_prototypes_ir: {tmp_path / out / 'p_ir.npz'}",
            ]
        )
    )
    monkeypatch.setattr(sim_encoder_train, "_data", _tiny_data)
    save = sim_encoder_train._save

    def save_then_stop(ckpt, model, anchors, opt, epoch):
        save(ckpt, model, anchors, opt, epoch)
        if stop_after is not None and epoch == stop_after:
            raise _Interrupted

    monkeypatch.setattr(sim_encoder_train, "_save", save_then_stop)
    assert sim_encoder_train.run(str(cfg)) == 0
    return torch.load(tmp_path / out / "last.pt", weights_only=True)


def test_training_resumed_after_an_interruption_ends_where_an_uninterrupted_run_ends(monkeypatch, tmp_path):
    whole = _run(monkeypatch, tmp_path, "whole")
    with pytest.raises(_Interrupted):
        _run(monkeypatch, tmp_path, "split", stop_after=1)
    assert not (tmp_path / "split" / "enc.onnx").exists()
    # The second call finds the checkpoint of epoch 1 and the cached features, and trains epoch 2.
    assert sorted(p.name for p in (tmp_path / "split").glob("front15_*.pt")) == [
        "front15_calib_ir.pt",
        "front15_calib_rgb.pt",
        "front15_train_ir.pt",
        "front15_train_ir_flip.pt",
        "front15_train_rgb.pt",
        "front15_train_rgb_flip.pt",
    ]
    split = _run(monkeypatch, tmp_path, "split")
    assert (tmp_path / "split" / "enc.onnx").is_file()
    assert whole["epoch"] == split["epoch"] == 2
    for k, v in whole["backbone"].items():
        assert torch.allclose(v.float(), split["backbone"][k].float(), atol=1e-6), k
    for k, v in whole["head"].items():
        assert torch.allclose(v, split["head"][k], atol=1e-6), k
    # The tail trained: its weights left ImageNet's, the frozen front did not.
    fresh = SimCropEncoder(16, 16, 0.0, tail_blocks=1).backbone.state_dict()
    key = "_blocks.{}._project_conv.weight"
    assert not torch.equal(whole["backbone"][key.format(15)], fresh[key.format(15)])
    assert torch.equal(whole["backbone"][key.format(14)], fresh[key.format(14)])
    # A checkpoint of another tail is refused, not loaded into the wrong layers.
    ck = tmp_path / "split" / "last.pt"
    torch.save(torch.load(ck, weights_only=True) | {"tail_blocks": 2}, ck)
    with pytest.raises(ValueError, match="tail_blocks"):
        _run(monkeypatch, tmp_path, "split")
