"""The shipped detector model: size, interface, behaviour on empty sky and on real validation clips."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from perception.detection import DetectorConfig, build_detector
from perception.types import CameraIntrinsics, Frame

REPO = Path(__file__).resolve().parents[3]
MODEL = REPO / "models" / "detector" / "eyeinsky_det.onnx"


def _frame(img: np.ndarray, modality: str) -> Frame:
    h, w = img.shape[:2]
    return Frame(image=img, timestamp=0.0, seq=0, modality=modality,
                 intrinsics=CameraIntrinsics.from_hfov(w, h, 0.6))


def test_shipped_model_is_small_and_has_the_interface() -> None:
    import onnx

    assert MODEL.is_file() and MODEL.stat().st_size < 25 * 2**20
    meta = {p.key: p.value for p in onnx.load(str(MODEL)).metadata_props}
    assert meta["format"] == "eyeinsky-centernet-v1"
    det = build_detector(DetectorConfig(threads=1, providers=["CPUExecutionProvider"]), "rgb")
    outs = det.session.run(None, {"image": np.zeros((1, 3, 256, 320), np.float32)})
    assert [o.shape for o in outs] == [(1, 1, 64, 80), (1, 4, 64, 80), (1, 4, 64, 80)]


def test_shipped_model_finds_nothing_in_empty_sky() -> None:
    rng = np.random.default_rng(0)
    sky = np.zeros((512, 640, 3), np.uint8)
    sky[:] = (200, 160, 120)  # BGR blue sky, gentle gradient and sensor noise
    sky = np.clip(sky + np.linspace(-20, 20, 512)[:, None, None] + rng.normal(0, 2, sky.shape), 0, 255)
    det = build_detector(DetectorConfig(threads=1, providers=["CPUExecutionProvider"]), "rgb")
    confident = [d for d in det.detect(_frame(sky.astype(np.uint8), "rgb")) if d.score >= 0.3]
    assert confident == []


@pytest.mark.slow
def test_shipped_model_on_real_validation_clips() -> None:
    from perception.datasets.real_footage import iter_frames, read_labels, read_manifest, split_clips
    from perception.training.detector_eval import DetectionStats

    _, val = split_clips(read_manifest())
    for modality, sensor in (("ir", "IR"), ("rgb", "RGB")):
        det = build_detector(DetectorConfig(threads=2, providers=["CPUExecutionProvider"]), modality)
        st = DetectionStats()
        for clip in [c for c in val if c.sensor == sensor][::8]:
            labels = read_labels(clip)
            for fi, img in iter_frames(clip, 50):
                dets = det.detect(_frame(img, modality))
                st.add(np.asarray([d.box for d in dets], np.float32).reshape(-1, 4),
                       np.asarray([d.score for d in dets], np.float32),
                       np.asarray([b for _, b in labels.get(fi, [])], np.float32).reshape(-1, 4))
        assert st.n_gt > 20
        assert st.best_f1()["F1"] >= 0.6, (modality, st.best_f1())
