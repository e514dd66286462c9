"""Classification metrics: confusion matrices per frame and per track, P/R/F1, macro-F1."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from evaluation.classification import PRED_LABELS, evaluate_classification
from evaluation.sequences import EvalBox, Sequence
from perception.types import CLASS_NAMES


def _two_objects(frames: int = 10) -> Sequence:
    boxes = [EvalBox(f, 1, (0, 0, 10, 10), label="drone") for f in range(frames)]
    boxes += [EvalBox(f, 2, (50, 50, 60, 60), label="bird") for f in range(frames)]
    return Sequence("s", boxes, num_frames=frames)


def test_correct_labels_are_perfect(make_gt):
    gt = make_gt("s", frames=30, objects=4)
    r = evaluate_classification({"s": gt}, {"s": gt})
    for cm in (r.per_frame, r.per_track):
        assert cm.macro_f1 == pytest.approx(1.0)
        assert cm.accuracy == pytest.approx(1.0)
        assert (cm.matrix[:, : len(CLASS_NAMES)] == np.diag(cm.matrix.diagonal())).all()
        assert cm.matrix[:, -1].sum() == 0
    assert r.per_track.num == 4


def test_hand_computed_confusion_and_macro_f1():
    gt = _two_objects()
    pred = [
        replace(b, track_id=10, label="unknown" if b.frame < 4 else "drone")
        for b in gt.boxes
        if b.track_id == 1
    ]
    pred += [replace(b, track_id=20, label="drone") for b in gt.boxes if b.track_id == 2]
    pred.append(EvalBox(3, 30, (200, 200, 210, 210), label="helicopter"))  # matches no GT: not counted
    r = evaluate_classification({"s": gt}, {"s": Sequence("s", pred, num_frames=10)})
    f = r.per_frame
    d, b, u = (PRED_LABELS.index(x) for x in ("drone", "bird", "unknown"))
    assert f.matrix[0, d] == 6 and f.matrix[0, u] == 4 and f.matrix[1, d] == 10 and f.num == 20
    assert f.recall("drone") == pytest.approx(0.6)
    assert f.precision("drone") == pytest.approx(6 / 16)
    assert f.f1("drone") == pytest.approx(12 / 26)
    assert f.recall("bird") == 0.0 and f.precision("bird") is None and f.f1("bird") == 0.0
    assert f.active_classes() == ["drone", "bird"]
    assert f.macro_f1 == pytest.approx((12 / 26 + 0.0) / 2)
    assert f.unknown_rate == pytest.approx(4 / 20)
    t = r.per_track
    assert t.num == 2 and t.matrix[0, d] == 1 and t.matrix[1, d] == 1
    assert t.f1("drone") == pytest.approx(2 / 3) and t.macro_f1 == pytest.approx(1 / 3)


def test_track_label_last_versus_majority():
    gt = _two_objects()
    pred = [replace(b, label="drone" if b.frame < 8 else "bird") for b in gt.boxes if b.track_id == 1]
    seqs = ({"s": gt}, {"s": Sequence("s", pred, num_frames=10)})
    last = evaluate_classification(*seqs, track_label="last").per_track
    major = evaluate_classification(*seqs, track_label="majority").per_track
    assert last.matrix[0, PRED_LABELS.index("bird")] == 1
    assert major.matrix[0, PRED_LABELS.index("drone")] == 1
    with pytest.raises(ValueError, match="track_label"):
        evaluate_classification(*seqs, track_label="first")


def test_per_sequence_results_and_label_normalisation():
    gt = _two_objects()
    pred = [replace(b, label="Drone?") for b in gt.boxes]  # not a class name: counts as unknown
    r = evaluate_classification({"s": gt, "empty": Sequence("empty", [])}, {"s": Sequence("s", pred)})
    frame_cm, track_cm = r.per_sequence["s"]
    assert frame_cm.matrix[:, PRED_LABELS.index("unknown")].sum() == 20
    assert r.per_sequence["empty"][0].num == 0 and r.per_sequence["empty"][0].macro_f1 is None
    assert r.to_dict()["per_frame"]["cols"] == list(PRED_LABELS)
