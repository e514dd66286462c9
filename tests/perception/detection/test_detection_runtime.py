"""Runtime detector: boxes mapped back to frame pixels, clear errors for bad model files, RF-DETR adapter."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from app.config_loading import validate
from app.errors import ConfigError, InputError
from bench.detector_latency import measure_latency
from perception.detection import DetectorConfig, build_detector
from perception.types import CameraIntrinsics, Frame


def _frame(img: np.ndarray, modality: str = "rgb") -> Frame:
    h, w = img.shape[:2]
    return Frame(
        image=img, timestamp=0.0, seq=0, modality=modality, intrinsics=CameraIntrinsics.from_hfov(w, h, 0.6)
    )


def _cfg(path: Path, **kw) -> DetectorConfig:
    kw = {"box_scale_rgb": 1.0, "box_scale_ir": 1.0, "box_pad_rgb": 0.0, "box_pad_ir": 0.0, **kw}
    return DetectorConfig(model=str(path), providers=["CPUExecutionProvider"], threads=1, **kw)


def test_box_mapped_back_to_frame_pixels(centernet_onnx: Path) -> None:
    # 128x64 RGB frame, scale 0.5 -> 64x32 input; an 8x8 bright square at frame (40..48, 16..24) fills
    # exactly the stride-4 cell (5, 2) of the input, whose centre is (22, 10); ltrb 4 px -> (18,6,26,14) in
    # input pixels -> (36,12,52,28) in frame pixels.
    img = np.zeros((64, 128, 3), np.uint8)
    img[16:24, 40:48] = 255
    det = build_detector(_cfg(centernet_onnx), "rgb")
    assert det.input_size(128, 64) == (64, 32)
    dets = det.detect(_frame(img))
    assert len(dets) == 1
    np.testing.assert_allclose(dets[0].box, [36, 12, 52, 28], atol=1e-4)
    assert dets[0].score == pytest.approx(1.0)
    assert dets[0].class_scores.shape == (4,)


def test_box_scale_grows_boxes_about_their_centre(centernet_onnx: Path) -> None:
    img = np.zeros((64, 128, 3), np.uint8)
    img[16:24, 40:48] = 255
    det = build_detector(_cfg(centernet_onnx, box_scale_rgb=1.25, box_scale_ir=1.0), "rgb")
    np.testing.assert_allclose(det.detect(_frame(img))[0].box, [34, 10, 54, 30], atol=1e-4)


def test_box_pad_adds_a_constant_margin_after_the_scale(centernet_onnx: Path) -> None:
    # raw (36,12,52,28): 16x16 -> x0.75 = 12x12 about (44,20) -> + 2 px each side = 16x16 again; the IR
    # settings must not leak into RGB.
    img = np.zeros((64, 128, 3), np.uint8)
    img[16:24, 40:48] = 255
    det = build_detector(_cfg(centernet_onnx, box_scale_rgb=0.75, box_pad_rgb=2.0, box_pad_ir=5.0), "rgb")
    np.testing.assert_allclose(det.detect(_frame(img))[0].box, [36, 12, 52, 28], atol=1e-4)
    det = build_detector(_cfg(centernet_onnx, box_pad_rgb=3.0), "rgb")
    np.testing.assert_allclose(det.detect(_frame(img))[0].box, [33, 9, 55, 31], atol=1e-4)


def test_area_resize_keeps_one_pixel_targets_that_bilinear_skips(centernet_onnx: Path) -> None:
    # One lit pixel at the corner of every 4x4 block, shrunk 4x: area averaging keeps 1/16 of each in
    # every input pixel (the toy model's heat), bilinear samples between pixels 1 and 2 of each block
    # and sees none of them. That is why "area" is the default and "linear" only for mild shrinks.
    img = np.zeros((64, 128, 3), np.uint8)
    img[::4, ::4] = 255
    area = build_detector(_cfg(centernet_onnx, input_scale_rgb=0.25, score_threshold=0.01), "rgb")
    linear = build_detector(
        _cfg(centernet_onnx, input_scale_rgb=0.25, score_threshold=0.01, resize="linear"), "rgb"
    )
    assert area.input_size(128, 64) == (32, 16)
    seen = area.detect(_frame(img))
    assert seen and all(d.score == pytest.approx(1 / 16, abs=1e-3) for d in seen)
    assert linear.detect(_frame(img)) == []
    with pytest.raises(ConfigError, match="resize"):
        validate({"resize": "cubic"}, DetectorConfig)


def test_ir_scale_one_and_grey_frames(centernet_onnx: Path) -> None:
    img = np.zeros((64, 64), np.uint8)  # a single-channel grey frame is accepted
    img[8:12, 16:20] = 200
    det = build_detector(_cfg(centernet_onnx), "ir")
    dets = det.detect(_frame(img, "ir"))
    assert len(dets) == 1
    np.testing.assert_allclose(dets[0].box, [14, 6, 22, 14], atol=1e-4)
    assert dets[0].score == pytest.approx(200 / 255, rel=1e-5)


def test_score_threshold_and_empty_frame(centernet_onnx: Path) -> None:
    img = np.zeros((64, 64, 3), np.uint8)
    img[8:12, 16:20] = 20  # score 20/255 ~ 0.08 < 0.1
    det = build_detector(_cfg(centernet_onnx, score_threshold=0.1), "ir")
    assert det.detect(_frame(img, "ir")) == []
    det_low = build_detector(_cfg(centernet_onnx, score_threshold=0.05), "ir")
    assert len(det_low.detect(_frame(img, "ir"))) == 1


def test_missing_truncated_and_wrong_models_name_the_file(
    tmp_path: Path, centernet_onnx: Path, rfdetr_graph
) -> None:
    missing = tmp_path / "nope.onnx"
    with pytest.raises(InputError, match="nope.onnx.*not found"):
        build_detector(_cfg(missing), "rgb")
    trunc = tmp_path / "trunc.onnx"
    trunc.write_bytes(centernet_onnx.read_bytes()[:200])
    with pytest.raises(InputError, match="trunc.onnx"):
        build_detector(_cfg(trunc), "rgb")
    rf = rfdetr_graph(tmp_path / "rf.onnx", np.zeros((1, 5, 4)), np.zeros((1, 5, 3)))
    with pytest.raises(InputError, match="rf.onnx.*rfdetr_onnx"):
        build_detector(_cfg(rf), "rgb")  # an RF-DETR file under the default backend
    with pytest.raises(InputError, match="tiny_det.onnx.*RF-DETR"):
        build_detector(_cfg(centernet_onnx, backend="rfdetr_onnx"), "rgb")


def test_config_is_strict() -> None:
    with pytest.raises(ConfigError, match="score_treshold"):
        validate({"score_treshold": 0.2}, DetectorConfig, "cfg.yaml")
    with pytest.raises(ConfigError, match="backend"):
        validate({"backend": "yolo"}, DetectorConfig, "cfg.yaml")


def test_rfdetr_adapter_maps_normalised_cxcywh_to_pixels(tmp_path: Path, rfdetr_graph) -> None:
    q, c = 300, 4
    dets = np.full((1, q, 4), 0.05, np.float32)
    labels = np.full((1, q, c + 1), -8.0, np.float32)
    dets[0, 0] = [0.5, 0.25, 0.1, 0.2]
    labels[0, 0, 2] = 3.0  # class 2, sigmoid ~0.95
    dets[0, 1] = [0.2, 0.8, 0.05, 0.05]
    labels[0, 1, 0] = 0.0  # class 0, sigmoid 0.5
    labels[0, 3, c] = 2.0  # the last column is a class like any other (RF-DETR post-processing)
    dets[0, 3] = [0.9, 0.9, 0.1, 0.1]
    path = rfdetr_graph(tmp_path / "rfdetr.onnx", dets, labels, size=64)
    det = build_detector(_cfg(path, backend="rfdetr_onnx"), "rgb")
    img = np.zeros((512, 640, 3), np.uint8)
    out = det.detect(_frame(img))
    assert len(out) == 3  # every other query scores sigmoid(-8) < 0.1
    assert out[1].class_id == c and out[1].score == pytest.approx(1 / (1 + np.exp(-2.0)), rel=1e-5)
    out = [out[0], out[2]]
    np.testing.assert_allclose(out[0].box, [288.0, 76.8, 352.0, 179.2], atol=1e-3)
    assert out[0].class_id == 2 and out[0].score == pytest.approx(1 / (1 + np.exp(-3.0)), rel=1e-5)
    np.testing.assert_allclose(out[1].box, [112.0, 396.8, 144.0, 422.4], atol=1e-3)
    assert out[1].class_id == 0 and out[1].score == pytest.approx(0.5)


def test_measure_latency_rows(centernet_onnx: Path) -> None:
    rows = measure_latency(centernet_onnx, sizes=[(640, 512), (360, 360)], runs=3, warmup=1, threads=1)
    by = {(r["frame"], r["modality"]): r for r in rows}
    assert by[("640x512", "rgb")]["input"] == "320x256"
    assert by[("640x512", "ir")]["input"] == "640x512"
    assert by[("360x360", "ir")]["input"] == "352x352"
    assert all(r["median_ms"] > 0 and r["p90_ms"] >= r["median_ms"] for r in rows)


@pytest.mark.parametrize("spin_wait", [False, True])
def test_the_detector_session_busy_waits_only_when_asked(centernet_onnx: Path, spin_wait: bool) -> None:
    """``detector.spin_wait`` reaches onnxruntime: its worker threads busy-wait between parallel
    sections (its own default) or sleep (on two cores the spin starves the stages after the detector)."""
    cfg = _cfg(centernet_onnx, spin_wait=spin_wait).model_copy(update={"threads": 2})
    det = build_detector(cfg, "rgb")
    opts = det.session.get_session_options()
    assert opts.get_session_config_entry("session.intra_op.allow_spinning") == ("1" if spin_wait else "0")
    assert opts.intra_op_num_threads == 2
    img = np.zeros((64, 128, 3), np.uint8)
    img[16:24, 40:48] = 255
    assert len(det.detect(_frame(img))) == 1  # and it still detects
