"""End-to-end: teacher training, distillation (both modes), resume, export, runtime load (slow)."""

import json

import numpy as np
import pytest
import yaml

pytestmark = pytest.mark.slow


def _synthetic_cache(path, n_per=6, size=96):
    rng = np.random.default_rng(0)
    out = {}
    for m in ("rgb", "ir"):
        imgs, ys, clips, val = [], [], [], []
        for split in (False, True):
            for c in range(4):
                for _k in range(n_per):
                    img = np.clip(rng.normal(40 + 50 * c, 15, (size, size, 3)), 0, 255).astype(np.uint8)
                    imgs.append(img if m == "rgb" else img[..., 0])
                    ys.append(c)
                    clips.append(f"{m}_{c}_{int(split)}")
                    val.append(split)
        out[m] = np.stack(imgs)
        out[f"{m}_y"], out[f"{m}_clip"], out[f"{m}_val"] = np.array(ys), np.array(clips), np.array(val)
        if m == "rgb":
            out["pir"] = out["rgb"][..., 0]
    np.savez(path, **out)


def test_train_distill_export_and_load(tmp_path):
    from perception.classification.config import ClassifierConfig
    from perception.classification.voting import build_track_classifier
    from training import classifier_train, distill_train

    _synthetic_cache(tmp_path / "cache.npz")
    t = {
        "out_dir": str(tmp_path / "teacher"),
        "cache": str(tmp_path / "cache.npz"),
        "epochs": 1,
        "batch_size": 16,
        "export_encoder": str(tmp_path / "rgb.onnx"),
        "export_prototypes": str(tmp_path / "p_rgb.npz"),
    }
    (tmp_path / "t.yaml").write_text(yaml.safe_dump(t))
    d = {
        "out_dir": str(tmp_path / "student"),
        "teacher_config": str(tmp_path / "t.yaml"),
        "teacher_dir": str(tmp_path / "teacher"),
        "cache": str(tmp_path / "cache.npz"),
        "feature_dir": str(tmp_path / "feat"),
        "epochs": 1,
        "paired_batch": 8,
        "ir_batch": 8,
        "export_encoder": str(tmp_path / "ir.onnx"),
        "export_prototypes": str(tmp_path / "p_ir.npz"),
    }
    (tmp_path / "d.yaml").write_text(yaml.safe_dump(d))
    s = dict(d, mode="supervised", out_dir=str(tmp_path / "sup"), export_encoder=None, export_prototypes=None)
    (tmp_path / "s.yaml").write_text(yaml.safe_dump(s))
    assert classifier_train.run(str(tmp_path / "t.yaml"), resume=False) == 0
    assert distill_train.run(str(tmp_path / "d.yaml"), resume=False) == 0
    assert distill_train.run(str(tmp_path / "s.yaml"), resume=False) == 0
    assert distill_train.run(str(tmp_path / "d.yaml"), resume=True) == 0  # all epochs done: finish only
    rep = json.loads((tmp_path / "student" / "report.json").read_text())
    assert rep["mode"] == "distill" and "teacher_on_ir_val_ir_prototypes" in rep
    assert 0.0 <= rep["ir_val_closed_set"]["macro_f1"] <= 1.0
    cfg = ClassifierConfig(
        rgb_encoder=str(tmp_path / "rgb.onnx"),
        rgb_prototypes=str(tmp_path / "p_rgb.npz"),
        ir_encoder=str(tmp_path / "ir.onnx"),
        ir_prototypes=str(tmp_path / "p_ir.npz"),
    )
    for modality in ("rgb", "ir"):
        tc = build_track_classifier(cfg, modality)
        assert tc.encoder.dim == 128 and tc.encoder.input_size == 96
