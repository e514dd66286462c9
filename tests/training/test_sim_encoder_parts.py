"""Parts of the simulated camera's encoder training (training/sim_crops.py, training/sim_encoder_train.py)."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("torch")

import torch  # noqa: E402

from perception.classification.prototypes import PrototypeClassifier  # noqa: E402
from training.sim_crops import jitter_box  # noqa: E402
from training.sim_encoder_train import SimCropEncoder, SimEncoderTrainConfig, _capped, write_prototypes  # noqa: E402


def test_jitter_moves_and_scales_boxes_about_their_centre_and_none_leaves_them():
    box = (10.0, 20.0, 30.0, 30.0)
    assert jitter_box(box, np.random.default_rng(0), 0.0, 0.0) == box
    rng = np.random.default_rng(1)
    out = np.array([jitter_box(box, rng, 0.1, 0.1) for _ in range(2000)])
    cx, cy = (out[:, 0] + out[:, 2]) / 2, (out[:, 1] + out[:, 3]) / 2
    assert abs(cx.mean() - 20.0) < 0.2 and abs(cy.mean() - 25.0) < 0.2
    assert cx.std() == pytest.approx(2.0, rel=0.1)  # 0.1 x the longer side (20 px)
    ratio = (out[:, 2] - out[:, 0]) / (out[:, 3] - out[:, 1])
    assert np.allclose(ratio, 2.0)  # the aspect is kept


def test_the_cap_keeps_at_most_n_crops_per_class_and_source_and_is_reproducible():
    y = np.array([0] * 50 + [1] * 5 + [0] * 30 + [3] * 40)
    part = np.array([0] * 55 + [1] * 70)
    d = {"y": y, "part": part, "rgb": np.arange(len(y))}
    a = _capped(d, 1, 20, 10, seed=0)
    b = _capped(d, 1, 20, 10, seed=0)
    assert np.array_equal(a["rgb"], b["rgb"])
    counts = {
        (int(p), int(c)): int(np.sum((a["part"] == p) & (a["y"] == c)))
        for p, c in {(0, 0), (0, 1), (1, 0), (1, 3)}
    }
    assert counts == {(0, 0): 20, (0, 1): 5, (1, 0): 10, (1, 3): 10}


def test_the_prototype_files_are_rebuilt_byte_for_byte_and_calibrated(tmp_path):
    torch.manual_seed(0)
    model = SimCropEncoder(dim=16, hidden=0).eval()
    rng = np.random.default_rng(0)
    y = np.repeat(np.arange(4), 30)
    centres = rng.normal(size=(4, 1280)).astype(np.float32)
    feats = {
        m: torch.from_numpy(centres[y] + 0.3 * rng.normal(size=(120, 1280)).astype(np.float32))
        for m in ("rgb", "ir")
    }
    train, calib = {"y": y}, {"y": y}
    outs = []
    for run in ("a", "b"):
        cfg = SimEncoderTrainConfig(
            export_encoder=str(tmp_path / "enc.onnx"),
            export_prototypes=str(tmp_path / run / "p_rgb.npz"),
            export_prototypes_ir=str(tmp_path / run / "p_ir.npz"),
            crops_per_prototype=10,
            prototype_k=2,
        )
        report = write_prototypes(cfg, model, feats, train, feats, calib)
        outs.append([np.load(tmp_path / run / f"p_{m}.npz") for m in ("rgb", "ir")])
    for za, zb in zip(*outs, strict=True):
        assert za.files == zb.files
        for k in za.files:
            assert np.array_equal(za[k], zb[k]), k
    clf = PrototypeClassifier.load(tmp_path / "a" / "p_rgb.npz")
    assert np.bincount(clf.prototype_class).tolist() == [2, 2, 2, 2]
    # Separable classes: every calibration crop right, 2 % below the open-set threshold.
    assert report["rgb"]["calibration_per_crop"]["accuracy"] >= 0.95


def test_the_scenarios_rendered_whole_are_those_where_targets_of_several_classes_fly():
    from sim_fixtures.scenario import SUITE_DEFAULT, get_scenario
    from training.sim_crops import mixed_class_scenarios

    flying = {}
    for name in SUITE_DEFAULT:  # the classes seen in the rendered ground truth, every 90th frame
        sc = get_scenario(name, seed=0, width=360, height=360, hfov=0.6, duration_s=None)
        flying[name] = {
            g.class_name for i in range(0, sc.num_frames, 90) for g in sc.render_frame(i, ("rgb",)).gt
        }
    whole = mixed_class_scenarios()
    assert whole and list(whole) == [n for n in SUITE_DEFAULT if len(flying[n]) > 1]
