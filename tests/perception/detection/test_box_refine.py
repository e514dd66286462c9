"""Small-box refinement: tight on clear blobs, hands-off when the evidence is not clear."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from perception.detection import DetectorConfig, build_detector
from perception.detection.box_refine import RefineParams, refine_box, refine_boxes
from perception.types import Frame
from sim_fixtures.samples import random_training_sample

REPO = Path(__file__).resolve().parents[3]


def _sky(seed: int = 0, level: float = 150.0, noise: float = 2.0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.clip(rng.normal(level, noise, (120, 160)), 0, 255).astype(np.uint8)


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    return inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter)


@pytest.mark.parametrize("value", [40, 250])  # dark drone on bright sky, hot target in thermal
def test_a_few_pixel_blob_gets_its_own_extent(value: int) -> None:
    g = _sky()
    g[50:53, 70:74] = value  # 4 x 3 px object
    model_box = np.array([65.5, 45.0, 78.5, 58.0])  # the detector's ~13 px floor
    out = refine_box(g, model_box)
    np.testing.assert_allclose(out, [70, 50, 74, 53])
    assert _iou(model_box, out) < 0.1  # the model's box would have missed at IoU 0.5


def test_faint_blob_clutter_and_large_boxes_keep_the_model_box() -> None:
    g = _sky(noise=3.0)
    g[50:53, 70:74] = 154  # 4 grey levels above a noise of 3: not clear evidence
    box = np.array([65.5, 45.0, 78.5, 58.0])
    np.testing.assert_array_equal(refine_box(g, box), box)

    g = _sky()
    g[50:53, 60:100] = 40  # a wire/branch running through the window: the blob touches its edge
    np.testing.assert_array_equal(refine_box(g, box), box)

    g = _sky()
    g[40:70, 60:95] = 40
    big = np.array([58.0, 38.0, 97.0, 72.0])  # beyond max_size_px: the model's box is trusted
    np.testing.assert_array_equal(refine_box(g, big, RefineParams(max_size_px=24.0)), big)


def test_refine_boxes_skips_low_scores_and_does_not_modify_its_input() -> None:
    g = _sky()
    g[50:53, 70:74] = 40
    boxes = np.array([[65.5, 45.0, 78.5, 58.0], [65.5, 45.0, 78.5, 58.0]], np.float32)
    before = boxes.copy()
    out = refine_boxes(np.dstack([g, g, g]), boxes, np.array([0.9, 0.1]), RefineParams())
    np.testing.assert_array_equal(boxes, before)
    np.testing.assert_allclose(out[0], [70, 50, 74, 53])
    np.testing.assert_array_equal(out[1], before[1])


def test_a_blob_a_little_larger_than_the_model_box_is_still_the_object() -> None:
    """The model's box is a regression of the size: a blob slightly beyond it is the object itself."""
    g = _sky()
    g[50:56, 60:76] = 40  # 16 x 6 px drone
    short = np.array([61.0, 50.5, 75.0, 55.5])  # the model's box, a pixel short in each side
    np.testing.assert_array_equal(refine_box(g, short, RefineParams(max_growth=1.0)), short)
    np.testing.assert_allclose(refine_box(g, short, RefineParams(max_growth=1.5)), [60, 50, 76, 56])


def test_a_window_reaching_clutter_retries_smaller() -> None:
    """Foliage around the first window makes its ring's noise swamp the peak; the smaller window's ring
    lies on clean sky and reads the blob."""
    rng = np.random.default_rng(0)
    g = _sky()
    g[50:53, 70:76] = 40
    foliage = np.clip(rng.normal(110, 45, g.shape), 0, 255).astype(np.uint8)
    around = np.ones_like(g, bool)
    around[38:65, 60:87] = False  # clean sky only near the object
    g[around] = foliage[around]
    box = np.array([63.0, 41.5, 83.0, 61.5])  # the model's ~20 px floor
    np.testing.assert_array_equal(refine_box(g, box, RefineParams(max_size_px=32.0)), box)
    out = refine_box(g, box, RefineParams(max_size_px=32.0, retry_window=0.6))
    np.testing.assert_allclose(out, [70, 50, 76, 53])


def test_a_thin_blob_loses_its_half_contrast_border_rows() -> None:
    """Blur spreads a 2 px tall object over a row more on each side at half its contrast."""
    g = _sky(noise=1.0)
    g[50:52, 60:74] = 30  # 14 x 2 px, contrast 120
    g[49, 60:74] = 100  # half-contrast rows above and below
    g[52, 60:74] = 95
    box = np.array([58.0, 45.0, 76.0, 57.0])
    kept = refine_box(g, box, RefineParams(threshold_frac=0.4, max_growth=1.5))
    np.testing.assert_allclose(kept, [60, 49, 74, 53])
    trimmed = refine_box(g, box, RefineParams(threshold_frac=0.4, max_growth=1.5, thin_px=4, thin_frac=0.6))
    np.testing.assert_allclose(trimmed, [60, 50, 74, 52])


def test_refinement_tightens_loose_boxes_on_simulated_frames() -> None:
    """On fresh random simulator frames (not the suite), boxes with a detector's ~12 px floor around
    small targets (what the earlier simulator model drew) are refined to their GT extent."""
    rng = np.random.default_rng(2024)
    hits = {"loose": 0, "refined": 0}
    n_gt = 0
    for _ in range(60):
        s = random_training_sample(rng, 320, 256, modalities=("rgb",))
        gts = [np.asarray(g.box, float) for g in s.gt if max(g.box[2] - g.box[0], g.box[3] - g.box[1]) <= 8]
        if not gts:
            continue
        c = np.array([[(g[0] + g[2]) / 2, (g[1] + g[3]) / 2] for g in gts])
        loose = np.concatenate([c - 6.0, c + 6.0], axis=1)
        refined = refine_boxes(s.images["rgb"], loose, np.full(len(gts), 0.9), RefineParams())
        for g, lb, rb in zip(gts, loose, refined, strict=True):
            n_gt += 1
            hits["loose"] += _iou(lb, g) >= 0.5
            hits["refined"] += _iou(rb, g) >= 0.5
    assert n_gt >= 20
    assert hits["refined"] >= hits["loose"] + 0.3 * n_gt, hits


def test_refinement_keeps_the_shipped_models_hits_on_simulated_frames() -> None:
    """With the simulated camera's model, refined boxes find at least as many GT boxes at IoU >= 0.5."""
    rng = np.random.default_rng(2024)
    raw = DetectorConfig(
        model="models/detector/eyeinsky_det_sim_int8.onnx",
        input_scale_rgb=1.0,
        box_scale_rgb=1.0,
        box_pad_rgb=0.0,
        threads=1,
        providers=["CPUExecutionProvider"],
    )
    det_raw = build_detector(raw, "rgb", REPO)
    det_ref = build_detector(raw.model_copy(update={"refine_small_boxes": True}), "rgb", REPO)
    hits = {"raw": 0, "refined": 0}
    n_gt = 0
    for i in range(24):
        s = random_training_sample(rng, 320, 256, modalities=("rgb",))
        frame = Frame(image=s.images["rgb"], timestamp=0.0, seq=i, modality="rgb", intrinsics=s.intrinsics)
        for name, det in (("raw", det_raw), ("refined", det_ref)):
            boxes = [d.box for d in det.detect(frame) if d.score >= 0.3]
            for g in s.gt:
                gb = np.asarray(g.box, float)
                if name == "raw":
                    n_gt += 1
                hits[name] += any(_iou(b, gb) >= 0.5 for b in boxes)
    assert n_gt >= 30
    assert hits["raw"] >= 0.5 * n_gt, hits
    assert hits["refined"] >= hits["raw"], hits


def test_each_camera_has_its_own_refinement_and_thermal_stays_raw_by_default() -> None:
    cfg = DetectorConfig(
        model="models/detector/eyeinsky_det_sim_int8.onnx", refine_small_boxes=True, threads=1
    )
    rgb, ir = build_detector(cfg, "rgb", REPO), build_detector(cfg, "ir", REPO)
    assert rgb.refine == cfg.refine_rgb.params() and rgb.refine.max_growth > 1.0
    assert ir.refine is None  # the simulated thermal model's boxes beat the refinement's
    on = cfg.model_copy(update={"refine_ir": cfg.refine_ir.model_copy(update={"enabled": True})})
    assert build_detector(on, "ir", REPO).refine == on.refine_ir.params()
    assert build_detector(cfg.model_copy(update={"refine_small_boxes": False}), "rgb", REPO).refine is None
