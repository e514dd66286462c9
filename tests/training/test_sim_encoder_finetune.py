"""Fine-tuning the shipped sim encoder on runtime crops (training/sim_encoder_warmstart.py,
training/sim_encoder_finetune.py)."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytest.importorskip("torch")
pytest.importorskip("onnxruntime")

import torch  # noqa: E402

from perception.classification.encoder import OnnxEncoder  # noqa: E402
from perception.classification.prototypes import PrototypeClassifier  # noqa: E402
from training import sim_encoder_finetune  # noqa: E402
from training.sim_encoder_model import SimCropEncoder  # noqa: E402
from training.sim_encoder_warmstart import load_onnx_encoder, max_abs_difference  # noqa: E402

SHIPPED = Path(__file__).resolve().parents[2] / "models" / "classifier" / "sim_encoder.onnx"


def test_the_shipped_encoder_reads_back_into_torch_and_computes_what_the_file_computes():
    torch.manual_seed(0)
    model = SimCropEncoder(128, 256, 0.2, tail_blocks=2)
    assert max_abs_difference(model, SHIPPED) > 1e-2  # an untrained head is far from the file
    load_onnx_encoder(model, SHIPPED)
    assert max_abs_difference(model, SHIPPED) < 1e-4
    # The front stays ImageNet's: only the tail's and head's weights were read back.
    fresh = SimCropEncoder(128, 256, 0.2, tail_blocks=2)
    assert torch.equal(
        model.backbone._blocks[3]._project_conv.weight, fresh.backbone._blocks[3]._project_conv.weight
    )
    assert not torch.equal(
        model.backbone._blocks[15]._project_conv.weight, fresh.backbone._blocks[15]._project_conv.weight
    )


def test_a_head_of_another_shape_is_refused_with_the_layer_named():
    with pytest.raises(ValueError, match="head.0.weight"):
        load_onnx_encoder(SimCropEncoder(128, 64, 0.2, tail_blocks=2), SHIPPED)


def test_a_calibration_recording_never_trains(tmp_path):
    for s in (100, 101, 102):
        (tmp_path / f"s{s}.pkl").write_bytes(b"")
    cfg = sim_encoder_finetune.SimEncoderFinetuneConfig(
        runtime_train=[str(tmp_path / "s1*.pkl")], runtime_calibration=[str(tmp_path / "s101.pkl")]
    )
    train, cal = sim_encoder_finetune.train_and_calibration(cfg)
    assert [p.name for p in train] == ["s100.pkl", "s102.pkl"] and [p.name for p in cal] == ["s101.pkl"]
    cfg = cfg.model_copy(update={"runtime_calibration": [str(tmp_path / "s9*.pkl")]})
    with pytest.raises(SystemExit, match="no recording"):
        sim_encoder_finetune.train_and_calibration(cfg)


def _kinds(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Four kinds of synthetic crops (one per class) on a noisy grey sky."""
    rng = np.random.default_rng(seed)
    img = rng.integers(90, 140, size=(n, 96, 96, 3), dtype=np.uint8)
    y = np.arange(n) % 4
    for i, c in enumerate(y):
        if c == 0:
            img[i, 40:56, 40:56] = 250
        elif c == 1:
            img[i, 44:52, 20:76] = 10
        elif c == 2:
            img[i, 20:76, 44:52] = 250
        else:
            img[i, 30:66, 30:66] = 20
    return img, y


def test_a_fine_tune_learns_the_runtime_crops_and_writes_loadable_files(monkeypatch, tmp_path):
    def sets(cfg):
        train = {}
        for cam, seed in (("rgb", 1), ("ir", 2)):
            img, y = _kinds(32, seed)
            train[cam] = [(img[:16], y[:16], "runtime", None), (img[16:], y[16:], "samples", None)]
        cimg, cy = _kinds(16, 3)
        return train, {"rgb": (cimg, cy), "ir": (cimg, cy)}

    monkeypatch.setattr(sim_encoder_finetune, "camera_sets", sets)
    monkeypatch.setattr(sim_encoder_finetune, "train_and_calibration", lambda cfg: ([], []))
    out = tmp_path / "ft"
    cfg = sim_encoder_finetune.SimEncoderFinetuneConfig(
        out_dir=str(out),
        init_encoder=str(SHIPPED),
        tail_blocks=2,
        batch_size=16,
        epochs=3,
        lr=3e-3,
        prototype_k=1,
        export_encoder=str(out / "enc.onnx"),
        export_prototypes=str(out / "p_rgb.npz"),
        export_prototypes_ir=str(out / "p_ir.npz"),
    )
    path = tmp_path / "cfg.yaml"
    import yaml

    path.write_text(yaml.safe_dump(cfg.model_dump()))
    assert sim_encoder_finetune.run(str(path)) == 0
    enc = OnnxEncoder(out / "enc.onnx")
    img, y = _kinds(16, 4)
    for cam in ("rgb", "ir"):
        clf = PrototypeClassifier.load(out / f"p_{cam}.npz", expected_dim=enc.dim)
        pred = clf.predict_indices(enc.embed(list(img)))
        assert np.mean(pred == y) >= 0.9, cam
    # The encoder moved from its warm start.
    assert (
        max_abs_difference(load_onnx_encoder(SimCropEncoder(128, 256, 0.2, 2), out / "enc.onnx"), SHIPPED)
        > 1e-3
    )


def test_runtime_crops_are_capped_per_class_over_recordings_and_masked_samples_are_left_out():
    f = [torch.arange(n, dtype=torch.float32)[:, None] + 100 * k for k, n in enumerate((6, 4, 5))]
    blocks = [
        (f[0], np.array([0, 0, 0, 0, 1, 1]), "runtime", None),
        (f[1], np.array([0, 0, 3, 3]), "runtime", None),
        (f[2], np.array([3, 3, 3, 2, 2]), "samples", np.array([True, False, True, True, False])),
    ]
    feats, y, src = sim_encoder_finetune.select_runtime(blocks, per_class=3, seed=0)
    runtime = src == 0
    assert np.bincount(y[runtime], minlength=4).tolist() == [3, 2, 0, 2]  # drones 6 -> 3
    assert y[~runtime].tolist() == [3, 3, 2] and feats[torch.from_numpy(~runtime)].ravel().tolist() == [
        200,
        202,
        203,
    ]
