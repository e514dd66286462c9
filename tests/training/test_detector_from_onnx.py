"""The warm start rebuilt from the shipped simulator ONNX computes what the ONNX computes."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import onnxruntime as ort
import pytest
import torch

from training.detector_from_onnx import detector_from_onnx
from training.detector_train import train_mode

ONNX = Path(__file__).resolve().parents[2] / "models/detector/eyeinsky_det_sim.onnx"


@pytest.fixture(scope="module")
def pair():
    return detector_from_onnx(ONNX), ort.InferenceSession(str(ONNX), providers=["CPUExecutionProvider"])


def _both(pair, img: np.ndarray) -> tuple[list[np.ndarray], list[np.ndarray]]:
    model, sess = pair
    h, w = (img.shape[0] // 16) * 16, (img.shape[1] // 16) * 16  # the graph needs multiples of 16
    x = np.ascontiguousarray(img[:h, :w].transpose(2, 0, 1)[None].astype(np.float32))
    with torch.no_grad():
        got = [o.numpy() for o in model(torch.from_numpy(x))]
    return got, sess.run(None, {"image": x})


def _assert_same(got, ref) -> None:
    for g, r in zip(got, ref, strict=True):
        assert g.shape == r.shape
        # ltrb is in pixels (tens): compare relative to each output's own scale.
        np.testing.assert_allclose(g, r, rtol=0, atol=1e-4 * max(1.0, float(np.abs(r).max())))


def test_rendered_frames_match_the_onnx(pair) -> None:
    from sim_fixtures.scenario import get_scenario

    f = get_scenario("S7", seed=100, duration_s=2.0).render_frame(10, ("rgb", "thermal"))
    for key in ("rgb", "thermal"):
        got, ref = _both(pair, f.images[key])
        _assert_same(got, ref)
    # The frame holds a target, and both see it at the same cell.
    assert f.gt and float(ref[0].max()) > 0.05
    assert np.argmax(got[0]) == np.argmax(ref[0])


def test_real_frame_matches_the_onnx(pair) -> None:
    from evaluation.real_footage import iter_frames, read_manifest, split_clips

    _, val = split_clips(read_manifest())
    clip = next(c for c in val if c.sensor == "RGB")
    _, img = next(iter(iter_frames(clip, 1000)))
    _assert_same(*_both(pair, img))


def test_frozen_bn_train_mode_keeps_the_identity(pair) -> None:
    model, sess = pair
    train_mode(model, frozen_bn=True)
    assert not any(m.training for m in model.modules() if isinstance(m, torch.nn.BatchNorm2d))
    x = (np.random.default_rng(0).random((1, 3, 64, 96)) * 255).astype(np.float32)
    with torch.no_grad():
        heat = torch.sigmoid(model.raw(torch.from_numpy(x))[0]).numpy()
    np.testing.assert_allclose(heat, sess.run(None, {"image": x})[0], atol=1e-4)
    model.eval()


def test_wrong_architecture_is_one_clear_error(tmp_path) -> None:
    import onnx

    m = onnx.load(str(ONNX))
    conv = next(n for n in m.graph.node if n.op_type == "Conv")
    m.graph.node.remove(conv)
    bad = tmp_path / "bad.onnx"
    onnx.save(m, str(bad))
    with pytest.raises(ValueError, match="Conv nodes"):
        detector_from_onnx(bad)
