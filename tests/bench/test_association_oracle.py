"""Association oracles: perfect IDs undo a tracker's swaps but not its false positives; perfect
detections keep exactly the detections that found a target."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

from bench.association_oracle import (
    hota_table,
    oracle_runs,
    perfect_detections,
    perfect_ids,
    truth_as_detections,
)
from bench.common import SimRun
from evaluation import EvalBox, Sequence, evaluate_tracking

N = 40


def _crossing() -> Sequence:
    """Two 12x12 targets that cross in the middle of 40 frames, one 30 px above the other."""
    boxes = []
    for f in range(N):
        for tid, x, y in ((1, 20 + 5 * f, 100.0), (2, 220 - 5 * f, 130.0)):
            boxes.append(EvalBox(frame=f, track_id=tid, box=(x, y, x + 12.0, y + 12.0)))
    return Sequence("X", boxes, num_frames=N)


def _swapped_at_the_crossing(gt: Sequence) -> Sequence:
    """``gt`` as a tracker that swaps the two IDs where the targets cross, and keeps the swap."""
    boxes = [EvalBox(b.frame, (3 - b.track_id) if b.frame >= N // 2 else b.track_id, b.box) for b in gt.boxes]
    return Sequence("X", boxes, num_frames=N)


def _hota(gt: Sequence, pred: Sequence) -> float:
    return evaluate_tracking({"X": gt}, {"X": pred}).overall.hota


def test_perfect_ids_undo_a_swap_at_the_crossing():
    gt = _crossing()
    pred = _swapped_at_the_crossing(gt)
    assert _hota(gt, pred) < 0.8
    fixed = perfect_ids(pred, gt)
    assert _hota(gt, fixed) == pytest.approx(1.0, abs=1e-6)
    assert [b.box for b in fixed.boxes] == [b.box for b in pred.boxes]  # only the IDs change


def test_false_positives_stay_false_and_never_join_a_track():
    gt = _crossing()
    clutter = [EvalBox(f, 99, (300.0, 300.0, 310.0, 310.0)) for f in range(N)]  # one steady false track
    pred = Sequence("X", list(gt.boxes) + clutter, num_frames=N)
    fixed = perfect_ids(pred, gt)
    fp_ids = [b.track_id for b in fixed.boxes if b.box[0] == 300.0]
    assert len(fp_ids) == N and len(set(fp_ids)) == N  # a fresh ID every frame
    assert not set(fp_ids) & {1, 2}
    report = evaluate_tracking({"X": gt}, {"X": fixed}).overall
    assert report.assa == pytest.approx(1.0, abs=1e-6) and report.deta < 0.7  # still costs detection


@dataclass
class _Det:
    box: np.ndarray
    score: float


def test_perfect_detections_keep_every_found_target_whatever_its_score_and_nothing_else():
    gt = _crossing()
    frames = []
    for f in range(N):
        truth = [b for b in gt.boxes if b.frame == f]
        dets = [_Det(np.array(truth[0].box) + 1.0, 0.05)]  # target 1 found, at a score no tracker would use
        # target 2 missed: 9 px off, IoU 0.14
        dets.append(_Det(np.array(truth[1].box) + np.array([9.0, 0, 9.0, 0]), 0.9))
        dets.append(_Det(np.array([300.0, 300.0, 310.0, 310.0]), 0.95))  # clutter
        frames.append(dets)
    oracle = perfect_detections(frames, gt, N, min_iou=0.5)
    assert len(oracle.boxes) == N and {b.track_id for b in oracle.boxes} == {1}
    assert all(b.score == 0.05 for b in oracle.boxes)
    loose = perfect_detections(frames, gt, N, min_iou=0.1)  # now target 2's offset box counts
    assert {b.track_id for b in loose.boxes} == {1, 2} and len(loose.boxes) == 2 * N


def test_the_table_bounds_the_ratio_to_a_baseline():
    gt = _crossing()
    pred = _swapped_at_the_crossing(gt)

    @dataclass
    class _Rec:
        inputs: list

    frames = [
        ([_Det(np.array(b.box), 0.9) for b in gt.boxes if b.frame == f], None, f / 30, (400, 400))
        for f in range(N)
    ]
    runs = [SimRun("X", gt, pred, Sequence("X", [], num_frames=N))]
    kinds = oracle_runs({"X": _Rec(frames)}, runs)
    assert list(kinds) == ["tracker", "perfect IDs", "perfect detections"]
    kinds["baseline"] = [SimRun("X", gt, pred, Sequence("X", [], num_frames=N))]
    text = hota_table(kinds, {k: "baseline" for k in ("tracker", "perfect IDs", "perfect detections")})
    overall = next(line for line in text.splitlines() if line.startswith("| overall"))
    cells = [c.strip() for c in overall.strip("|").split("|")]
    tracker, ids, dets, base = cells[1:]
    assert tracker.endswith("(1.000×)") and base == tracker.split()[0]
    assert float(ids.split()[0]) == pytest.approx(100.0, abs=1e-4)
    assert float(dets.split()[0]) == pytest.approx(100.0, abs=1e-4)
    ratio = float(ids.split("(")[1].rstrip("×)"))
    assert ratio == pytest.approx(100.0 / float(base), rel=1e-3)


def test_truth_as_detections_feeds_the_tracker_every_ground_truth_box_and_keeps_the_rest():
    from perception.types import Homography

    gt = _crossing()

    @dataclass
    class _Rec:
        inputs: list
        gt: Sequence

    hm = Homography.identity()
    rec = _Rec([([_Det(np.zeros(4), 0.3)], hm, f / 30, (400, 400)) for f in range(N)], gt)
    (out,) = truth_as_detections({"X": rec}).values()
    assert len(out.inputs) == N and rec.inputs[0][0][0].score == 0.3  # the original is untouched
    dets, h, ts, size = out.inputs[7]
    assert h is hm and ts == 7 / 30 and size == (400, 400)
    assert sorted(tuple(d.box) for d in dets) == sorted(b.box for b in gt.boxes if b.frame == 7)
    assert {d.score for d in dets} == {1.0}
