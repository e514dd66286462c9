"""RF-DETR plug-in path: a real RFDETRNano (random init, offline) exported to ONNX runs through our adapter.

Runs only in the plug-ins venv (``make test-plugins``): rfdetr pins its own torch stack.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

pytestmark = pytest.mark.plugins


def _export_nano(out_dir: Path) -> Path:
    from rfdetr import RFDETRNano

    model = RFDETRNano(pretrain_weights=None)
    model.export(output_dir=str(out_dir))
    found = sorted(out_dir.rglob("*.onnx"))
    assert found, f"RF-DETR export wrote no .onnx into {out_dir}"
    return found[0]


def test_rfdetr_nano_export_runs_through_adapter(tmp_path: Path) -> None:
    import onnxruntime as ort

    from perception.detection import DetectorConfig, build_detector
    from perception.types import CameraIntrinsics, Frame

    path = _export_nano(tmp_path)
    sess = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    outs = {o.name: o.shape for o in sess.get_outputs()}
    assert "dets" in outs and "labels" in outs
    cfg = DetectorConfig(
        backend="rfdetr_onnx",
        model=str(path),
        score_threshold=0.0,
        max_detections=300,
        nms_iou=1.0,
        providers=["CPUExecutionProvider"],
    )
    det = build_detector(cfg, "rgb")
    img = np.random.default_rng(0).integers(0, 255, (512, 640, 3), dtype=np.uint8)
    frame = Frame(
        image=img, timestamp=0.0, seq=0, modality="rgb", intrinsics=CameraIntrinsics.from_hfov(640, 512, 0.6)
    )
    dets = det.detect(frame)
    # Reference: the raw outputs decoded by hand (normalised cxcywh -> frame pixels).
    raw_dets, raw_labels = sess.run(["dets", "labels"], {sess.get_inputs()[0].name: det.preprocess(img)})
    assert len(dets) > 0
    cx, cy, w, h = raw_dets[0].T
    ref = np.stack([(cx - w / 2) * 640, (cy - h / 2) * 512, (cx + w / 2) * 640, (cy + h / 2) * 512], 1)
    ref[:, [0, 2]] = ref[:, [0, 2]].clip(0, 640)
    ref[:, [1, 3]] = ref[:, [1, 3]].clip(0, 512)
    for d in dets[:20]:
        assert 0 <= d.box[0] <= d.box[2] <= 640 and 0 <= d.box[1] <= d.box[3] <= 512
        assert np.min(np.abs(ref - d.box).max(axis=1)) < 1e-3
    scores = 1 / (1 + np.exp(-raw_labels[0]))
    assert dets[0].score == pytest.approx(float(scores.max()), rel=1e-5)
