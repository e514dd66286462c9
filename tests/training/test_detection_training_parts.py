"""Detector training pieces: targets, crops that keep boxes on their objects, metrics, decoding."""

from __future__ import annotations

import numpy as np
import pytest

from perception.detection.decode import decode, nms
from training.detector_data import Sample, affine_crop, copy_paste
from training.detector_eval import DetectionStats, match_frame
from training.detector_train import SimPool, make_targets


def test_targets_peak_at_centre_and_weights_sum_to_one_per_box() -> None:
    boxes = np.array([[10, 10, 22, 18], [60, 40, 100, 80]], np.float32)
    t = make_targets(boxes, np.array([0, 2]), 32, 32)
    assert t["heat"][3, 4] == 1.0 and t["heat"][15, 20] == 1.0  # centres (16,14)->(4,3), (80,60)->(20,15)
    assert int((t["heat"] == 1.0).sum()) == 2
    small = t["cls"] == 0
    big = t["cls"] == 2
    assert t["weight"][small].sum() == pytest.approx(1.0, rel=1e-5)
    assert t["weight"][big].sum() == pytest.approx(1.0, rel=1e-5)
    np.testing.assert_allclose(t["box"][:, 3, 4], boxes[0])
    assert big.sum() > small.sum() >= 1  # larger boxes regress from more cells


def test_affine_crop_boxes_stay_on_their_objects() -> None:
    rng = np.random.default_rng(1)
    img = np.zeros((256, 320, 3), np.uint8)
    img[100:112, 150:170] = 255
    box = np.array([[150, 100, 170, 112]], np.float32)
    for _ in range(20):
        s = affine_crop(img, box, np.array([1]), 96, rng)
        if len(s.boxes) == 0:
            continue
        x1, y1, x2, y2 = s.boxes[0]
        inside = s.image[int(y1) + 1 : int(y2) - 1, int(x1) + 1 : int(x2) - 1]
        assert inside.size and inside.mean() > 200  # the box still covers the bright object
        ring = s.image[max(int(y1) - 3, 0) : int(y2) + 3, max(int(x1) - 3, 0) : int(x2) + 3, 0].astype(float)
        assert ring.sum() / 255 < 1.6 * (x2 - x1 + 2) * (y2 - y1 + 2)  # and is tight around it


def test_copy_paste_adds_labelled_target() -> None:
    rng = np.random.default_rng(0)
    bg = Sample(np.full((96, 96, 3), 100, np.uint8), np.zeros((0, 4), np.float32), np.zeros(0, np.int64))
    donor_img = np.full((96, 96, 3), 100, np.uint8)
    donor_img[40:50, 30:44] = 250
    donor = Sample(donor_img, np.array([[30, 40, 44, 50]], np.float32), np.array([3]))
    out = copy_paste(bg, donor, rng)
    assert len(out.boxes) == 1 and out.cls[0] == 3
    x1, y1, x2, y2 = out.boxes[0].astype(int)
    assert out.image[y1 + 2 : y2 - 2, x1 + 2 : x2 - 2].mean() > 200


def test_matching_and_ap() -> None:
    gt = np.array([[0, 0, 10, 10], [20, 20, 30, 30]], np.float32)
    pred = np.array([[0, 0, 10, 11], [50, 50, 60, 60], [20, 20, 31, 30]], np.float32)
    scores = np.array([0.9, 0.8, 0.3], np.float32)
    m = match_frame(pred, scores, gt)
    assert m[0] > 0.9 and m[1] == 0 and m[2] > 0.9
    st = DetectionStats()
    st.add(pred, scores, gt)
    r = st.at(0.5)
    assert (r["TP"], r["FP"], r["R"]) == (1, 1, 0.5)
    best = st.best_f1()
    assert best["F1"] == pytest.approx(0.8)  # all three: P 2/3, R 1
    assert st.ap50() == pytest.approx(0.5 * 1.0 + 0.5 * 2 / 3)


def test_decode_peaks_and_nms() -> None:
    heat = np.zeros((16, 16), np.float32)
    heat[4, 5] = 0.9
    heat[4, 6] = 0.5  # not a local maximum
    heat[10, 10] = 0.7
    ltrb = np.full((4, 16, 16), 6.0, np.float32)
    boxes, scores, _ = decode(heat, ltrb, None, score_threshold=0.1)
    np.testing.assert_allclose(scores, [0.9, 0.7])
    np.testing.assert_allclose(boxes[0], [16, 12, 28, 24])
    b = np.array([[0, 0, 10, 10], [1, 1, 11, 11], [30, 30, 40, 40]], np.float32)
    assert list(nms(b, np.array([0.5, 0.9, 0.1]), 0.5)) == [1, 2]


def test_sim_pool_grey_only_keeps_the_thermal_and_pseudo_ir_renders(tmp_path) -> None:
    rng = np.random.default_rng(0)
    colour = rng.integers(0, 255, (16, 16, 3), dtype=np.uint8)
    grey = np.repeat(rng.integers(0, 255, (16, 16, 1), dtype=np.uint8), 3, axis=2)
    # One render: rgb, thermal, pseudo-IR (as detector_simpool writes them), one box each.
    np.savez(
        tmp_path / "sim_pool_000.npz",
        images=np.stack([colour, grey, 255 - grey]),
        box_start=np.array([0, 1, 2, 3]),
        boxes=np.tile(np.array([[2, 2, 8, 8]], np.float32), (3, 1)),
        cls=np.zeros(3, np.int64),
    )
    pattern = str(tmp_path / "sim_pool_*.npz")
    assert SimPool(pattern).refresh() == 3
    pool = SimPool(pattern, grey_only=True)
    assert pool.refresh() == 2
    assert all(np.array_equal(im[..., 0], im[..., 2]) for im in pool.images)
    assert all(len(b) == 1 for b in pool.boxes)
