"""Detection metrics: P/R/F1 under the IoU and centre-distance rules, COCO-style AP50, breakdowns."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from evaluation.detection import average_precision, evaluate_detection
from evaluation.sequences import EvalBox, Sequence


def _seq(boxes, n=None, **meta):
    return Sequence("s", boxes, num_frames=n, meta=meta)


def test_perfect_detections_give_f1_and_ap50_of_one(make_gt):
    gt = make_gt("s", frames=30, objects=3)
    r = evaluate_detection({"s": gt}, {"s": gt})
    m = r.per_sequence["s"]
    assert m.ap50 == pytest.approx(1.0)
    for rule in (m.iou, m.centre):
        assert (rule.precision, rule.recall, rule.f1) == (1.0, 1.0, 1.0)
        assert rule.fp == rule.fn == 0
    assert r.overall.ap50 == pytest.approx(1.0)
    assert r.overall.pr_precision == [1.0] * 101


def test_ap50_of_a_small_example_equals_the_hand_computed_value():
    # One frame, two objects; detections in score order: TP (0.9), FP (0.8), TP (0.7).
    gt = _seq([EvalBox(0, 1, (0, 0, 10, 10)), EvalBox(0, 2, (50, 50, 60, 60))])
    pred = _seq(
        [
            EvalBox(0, -1, (0, 0, 10, 10), score=0.9),
            EvalBox(0, -1, (100, 100, 110, 110), score=0.8),
            EvalBox(0, -1, (51, 50, 61, 60), score=0.7),
        ]
    )
    # recall 0.5 at precision 1, then recall 1.0 at precision 2/3; interpolated precision is 1 for
    # the 51 recall points 0..0.50 and 2/3 for the 50 points 0.51..1.
    expected = (51 * 1.0 + 50 * (2 / 3)) / 101
    assert evaluate_detection({"s": gt}, {"s": pred}).overall.ap50 == pytest.approx(expected)


def test_ap50_pools_frames_and_counts_a_duplicate_as_false_positive():
    gt = _seq([EvalBox(0, 1, (0, 0, 10, 10)), EvalBox(1, 1, (0, 0, 10, 10))])
    pred = _seq(
        [
            EvalBox(0, -1, (0, 0, 10, 10), score=0.9),
            EvalBox(1, -1, (200, 0, 210, 10), score=0.95),  # FP with the highest score
            EvalBox(1, -1, (0, 0, 10, 10), score=0.6),
            EvalBox(1, -1, (0, 0, 10, 11), score=0.5),
        ]
    )  # duplicate of an already matched GT
    # Score order FP, TP, TP, FP: precision envelope 2/3 up to recall 1.
    r = evaluate_detection({"s": gt}, {"s": pred})
    assert r.overall.ap50 == pytest.approx(2 / 3)
    assert (r.overall.iou.tp, r.overall.iou.fp, r.overall.iou.fn) == (2, 2, 0)


def test_average_precision_edge_cases():
    assert average_precision(np.zeros(0), np.zeros(0, bool), 0)[0] is None
    assert average_precision(np.zeros(0), np.zeros(0, bool), 3)[0] == 0.0
    ap, q = average_precision(np.array([0.9, 0.1]), np.array([False, False]), 2)
    assert ap == 0.0 and not q.any()


def test_iou_and_centre_rules_disagree_where_they_should():
    # Big box shifted 4 px: IoU ~0.85 (TP), centres 4 px apart (not a TP under the thesis's rule).
    # Tiny box shifted 2 px: IoU 0.33 (not a TP), centres 2 px apart (TP).
    gt = _seq([EvalBox(0, 1, (0, 0, 40, 40)), EvalBox(0, 2, (100, 100, 104, 104))])
    pred = _seq([EvalBox(0, 1, (4, 0, 44, 40)), EvalBox(0, 2, (102, 100, 106, 104))])
    m = evaluate_detection({"s": gt}, {"s": pred}).overall
    assert (m.iou.tp, m.iou.fp, m.iou.fn) == (1, 1, 1)
    assert (m.centre.tp, m.centre.fp, m.centre.fn) == (1, 1, 1)
    assert m.iou.f1 == pytest.approx(0.5)
    # Centre rule is strict: exactly 3 px apart is not a TP.
    m3 = evaluate_detection({"s": gt}, {"s": _seq([EvalBox(0, 1, (3, 0, 43, 40))])}).overall
    assert m3.centre.tp == 0 and m3.iou.tp == 1


def test_min_score_filters_prf_but_not_ap(make_gt):
    gt = make_gt("s", frames=20, objects=2)
    pred = Sequence("s", [replace(b, score=0.2 if b.track_id == 1 else 0.9) for b in gt.boxes], num_frames=20)
    r = evaluate_detection({"s": gt}, {"s": pred}, min_score=0.5)
    n1 = sum(b.track_id == 1 for b in gt.boxes)
    assert r.overall.iou.fn == n1 and r.overall.iou.fp == 0
    assert r.overall.ap50 == pytest.approx(1.0)


def test_per_class_and_distance_breakdowns():
    gt = Sequence(
        "s",
        [EvalBox(f, 1, (0, 0, 10, 10), label="drone", distance_m=30.0) for f in range(4)]
        + [EvalBox(f, 2, (50, 50, 60, 60), label="bird", distance_m=200.0) for f in range(4)],
        num_frames=4,
    )
    pred = Sequence(
        "s",
        [EvalBox(f, 1, (0, 0, 10, 10), label="drone") for f in range(4)]
        + [EvalBox(f, 2, (50, 50, 60, 60), label="drone") for f in range(2)],
        num_frames=4,
    )
    r = evaluate_detection({"s": gt}, {"s": pred}, distance_edges_m=(50.0, 150.0))
    assert r.recall_by_class["drone"].recall_iou == 1.0
    assert r.recall_by_class["bird"].recall_iou == 0.5
    assert r.recall_by_distance["<50m"].num_gt == 4
    assert r.recall_by_distance[">=150m"].recall_centre == 0.5
    # Class-aware: the two bird boxes labelled "drone" are drone false positives and bird misses.
    assert r.per_class["drone"].iou.fp == 2 and r.per_class["drone"].iou.recall == 1.0
    assert r.per_class["bird"].iou.tp == 0 and r.per_class["bird"].ap50 == 0.0


def test_clip_level_distance_bin_and_missing_predictions():
    gt = Sequence("clip", [EvalBox(0, 1, (0, 0, 10, 10))], meta={"distance_bin": "distant"})
    r = evaluate_detection({"clip": gt}, {})
    assert r.recall_by_distance["DISTANT"].num_gt == 1
    assert r.overall.iou.fn == 1 and r.overall.iou.precision is None and r.overall.ap50 == 0.0
    assert r.per_class == {}
