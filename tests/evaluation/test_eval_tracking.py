"""Tracking metrics: perfect output, an injected ID switch, and agreement with trackeval run directly."""

from __future__ import annotations

import contextlib
import io
from dataclasses import replace

import pytest

from evaluation.io import write_mot_gt, write_mot_pred
from evaluation.sequences import Sequence
from evaluation.tracking import evaluate_tracking


def test_ground_truth_against_itself_is_perfect(make_gt):
    gt = make_gt("a", frames=40, objects=3)
    r = evaluate_tracking({"a": gt}, {"a": gt})
    m = r.per_sequence["a"]
    assert m.hota == pytest.approx(1.0)
    assert m.deta == pytest.approx(1.0)
    assert m.assa == pytest.approx(1.0)
    assert m.loca == pytest.approx(1.0)
    assert m.idf1 == pytest.approx(1.0)
    assert m.mota == pytest.approx(1.0)
    assert (m.idsw, m.frag, m.ids, m.gt_ids) == (0, 0, 3, 3)
    assert r.overall.hota == pytest.approx(1.0)


def test_injected_id_switch_lowers_assa_and_counts_one_idsw(make_gt):
    gt = make_gt("a", frames=40, objects=2)
    switch_at = 20
    # Object 1 changes identity half-way: detection stays perfect, association does not.
    pred_boxes = [
        replace(b, track_id=77) if b.track_id == 1 and b.frame >= switch_at else b for b in gt.boxes
    ]
    pred = Sequence("a", pred_boxes, num_frames=40)
    m = evaluate_tracking({"a": gt}, {"a": pred}).per_sequence["a"]
    assert m.idsw == 1
    assert m.deta == pytest.approx(1.0)
    assert m.assa < 0.95
    assert m.hota < 1.0
    assert m.ids == 3
    assert m.idf1 < 1.0


def test_empty_predictions_score_zero(make_gt):
    gt = make_gt("a")
    m = evaluate_tracking({"a": gt}, {"a": Sequence("a", [])}).per_sequence["a"]
    assert m.hota == 0.0
    assert m.num_dets == 0
    assert m.num_gt_dets == len(gt.boxes)


def _trackeval_directly(tmp_path, gts: dict[str, Sequence], preds: dict[str, Sequence]):
    """Run trackeval's own Evaluator + MotChallenge2DBox on a temp folder in its expected layout."""
    with contextlib.redirect_stdout(io.StringIO()):
        import trackeval
    gt_root, tr_root = tmp_path / "gt", tmp_path / "trackers"
    for name, g in gts.items():
        # MotChallenge2DBox evaluates class 1 ("pedestrian") only: relabel every GT object as class 1.
        write_mot_gt(replace(g, boxes=[replace(b, label="drone") for b in g.boxes]), gt_root / name)
        write_mot_pred(preds[name], tr_root / "mine" / "data" / f"{name}.txt", with_labels=False)
    ds_cfg = {
        "GT_FOLDER": str(gt_root),
        "TRACKERS_FOLDER": str(tr_root),
        "SKIP_SPLIT_FOL": True,
        "SEQ_INFO": {n: g.num_frames for n, g in gts.items()},
        "TRACKERS_TO_EVAL": ["mine"],
        "PRINT_CONFIG": False,
        "CLASSES_TO_EVAL": ["pedestrian"],
    }
    ev_cfg = {
        "USE_PARALLEL": False,
        "PRINT_RESULTS": False,
        "PRINT_CONFIG": False,
        "TIME_PROGRESS": False,
        "OUTPUT_SUMMARY": False,
        "OUTPUT_DETAILED": False,
        "PLOT_CURVES": False,
        "LOG_ON_ERROR": None,
        "DISPLAY_LESS_PROGRESS": True,
    }
    with contextlib.redirect_stdout(io.StringIO()):
        evaluator = trackeval.Evaluator(ev_cfg)
        metrics = [
            trackeval.metrics.HOTA(),
            trackeval.metrics.CLEAR({"PRINT_CONFIG": False}),
            trackeval.metrics.Identity({"PRINT_CONFIG": False}),
        ]  # Evaluator adds Count itself
        res, _ = evaluator.evaluate([trackeval.datasets.MotChallenge2DBox(ds_cfg)], metrics)
    return res["MotChallenge2DBox"]["mine"]


def test_numbers_agree_with_trackeval_mot_challenge_evaluator(tmp_path, make_gt, make_tracker):
    gts = {f"s{k}": make_gt(f"s{k}", frames=60, objects=3 + k, seed=k) for k in range(2)}
    preds = {n: make_tracker(g, seed=10 + k) for k, (n, g) in enumerate(gts.items())}
    ours = evaluate_tracking(gts, preds)
    theirs = _trackeval_directly(tmp_path, gts, preds)
    for key, m in [*ours.per_sequence.items(), ("COMBINED_SEQ", ours.overall)]:
        t = theirs[key]["pedestrian"]
        assert m.hota == pytest.approx(t["HOTA"]["HOTA"].mean(), abs=1e-6)
        assert m.deta == pytest.approx(t["HOTA"]["DetA"].mean(), abs=1e-6)
        assert m.assa == pytest.approx(t["HOTA"]["AssA"].mean(), abs=1e-6)
        assert m.loca == pytest.approx(t["HOTA"]["LocA"].mean(), abs=1e-4)  # boxes round-trip at 1e-3 px
        assert m.mota == pytest.approx(t["CLEAR"]["MOTA"], abs=1e-6)
        assert m.idf1 == pytest.approx(t["Identity"]["IDF1"], abs=1e-6)
        assert (m.idsw, m.frag) == (t["CLEAR"]["IDSW"], t["CLEAR"]["Frag"])
        assert (m.ids, m.gt_ids) == (t["Count"]["IDs"], t["Count"]["GT_IDs"])
    # The synthetic tracker is imperfect in every way, so the comparison is not trivially 1 == 1.
    assert 0.3 < ours.overall.hota < 0.95
    assert ours.overall.idsw > 0
