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
    return Frame(
        image=img, timestamp=0.0, seq=0, modality=modality, intrinsics=CameraIntrinsics.from_hfov(w, h, 0.6)
    )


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


def test_flip_tta_makes_detection_mirror_equivariant() -> None:
    # Two small dark targets on a textured sky, placed asymmetrically.
    rng = np.random.default_rng(1)
    img = np.clip(rng.normal(170, 6, (256, 320, 3)), 0, 255).astype(np.uint8)
    img[100:106, 60:72] = 40
    img[180:184, 250:256] = 50

    def boxes(cfg: DetectorConfig, image: np.ndarray) -> np.ndarray:
        det = build_detector(cfg, "rgb")
        b = np.array([d.box for d in det.detect(_frame(image, "rgb")) if d.score >= 0.3]).reshape(-1, 4)
        return b[np.lexsort((b[:, 1], b[:, 0]))]

    base = dict(threads=1, providers=["CPUExecutionProvider"], input_scale_rgb=1.0)
    tta = DetectorConfig(**base, flip_tta_rgb=True)
    mirrored = np.ascontiguousarray(img[:, ::-1])
    a, b = boxes(tta, img), boxes(tta, mirrored)
    assert len(a) == 2
    back = np.stack([320 - b[:, 2], b[:, 1], 320 - b[:, 0], b[:, 3]], axis=1)
    back = back[np.lexsort((back[:, 1], back[:, 0]))]
    np.testing.assert_allclose(a, back, atol=0.51)  # equal up to the decoder's pixel grid
    # Each target is still found where it is, and the flip does not shift boxes.
    assert abs((a[0, 0] + a[0, 2]) / 2 - 66) < 3 and abs((a[1, 1] + a[1, 3]) / 2 - 182) < 3


@pytest.mark.slow
def test_shipped_model_on_real_validation_clips() -> None:
    from evaluation.real_footage import iter_frames, read_labels, read_manifest, split_clips
    from training.detector_eval import DetectionStats

    _, val = split_clips(read_manifest())
    for modality, sensor in (("ir", "IR"), ("rgb", "RGB")):
        det = build_detector(DetectorConfig(threads=2, providers=["CPUExecutionProvider"]), modality)
        st = DetectionStats()
        for clip in [c for c in val if c.sensor == sensor][::8]:
            labels = read_labels(clip)
            for fi, img in iter_frames(clip, 50):
                dets = det.detect(_frame(img, modality))
                st.add(
                    np.asarray([d.box for d in dets], np.float32).reshape(-1, 4),
                    np.asarray([d.score for d in dets], np.float32),
                    np.asarray([b for _, b in labels.get(fi, [])], np.float32).reshape(-1, 4),
                )
        assert st.n_gt > 20
        assert st.best_f1()["F1"] >= 0.6, (modality, st.best_f1())
