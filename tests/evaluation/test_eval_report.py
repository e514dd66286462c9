"""evaluate_sequences + write_report: markdown tables, JSON with every number, PNG plots."""

from __future__ import annotations

import json
from dataclasses import replace

import pytest

from evaluation.report import evaluate_sequences, render_markdown, write_report
from evaluation.sequences import Sequence


def _suite(make_gt, make_tracker):
    gt = {
        n: replace(
            make_gt(n, frames=30, objects=2, seed=k),
            meta={"description": f"scenario {n}", "camera": "Moving" if n[0] == "M" else "Stationary"},
        )
        for k, n in enumerate(("S1", "M1"))
    }
    pred = {n: make_tracker(g, seed=5) for n, g in gt.items()}
    return gt, pred


def test_write_report_files_and_numbers(tmp_path, make_gt, make_tracker):
    gt, pred = _suite(make_gt, make_tracker)
    report = evaluate_sequences(gt, pred)
    written = write_report(report, tmp_path, title="Sim RGB")
    assert set(written) == {
        "markdown",
        "json",
        "pr_curve",
        "detection_per_scenario",
        "tracking_per_scenario",
        "confusion_per_frame",
        "confusion_per_track",
    }
    for key, path in written.items():
        assert path.is_file() and path.stat().st_size > (1000 if key not in ("markdown", "json") else 100)
    data = json.loads(written["json"].read_text())  # strict JSON: NaN would not parse back as None
    assert data["title"] == "Sim RGB" and data["sequences"] == ["S1", "M1"]
    assert data["tracking"]["per_sequence"]["M1"]["hota"] == pytest.approx(
        report.tracking.per_sequence["M1"].hota
    )
    assert data["detection"]["overall"]["ap50"] == pytest.approx(report.detection.overall.ap50)
    assert len(data["detection"]["overall"]["pr_curve"]["precision"]) == 101
    assert data["tracking"]["overall"]["raw"]["HOTA"]["HOTA"][0] >= data["tracking"]["overall"]["hota"]
    md = written["markdown"].read_text()
    assert md.startswith("# Sim RGB")
    assert "| ID | Description | Objects | Camera | Recall | Precision | F1 | AP50 |" in md
    hota = report.tracking.per_sequence["S1"].hota
    assert f"| S1 | scenario S1 | 2 | Stationary | {100 * hota:.2f} |" in md
    assert "| Overall |" in md and "Confusion (rows GT, columns predicted)" in md


def test_separate_detections_and_task_selection(make_gt):
    gt = {"a": make_gt("a", frames=20, objects=2)}
    empty = {"a": Sequence("a", [])}
    r = evaluate_sequences(gt, gt, tasks=("detection", "tracking"), detections=empty)
    assert r.tracking.overall.hota == pytest.approx(1.0)
    assert r.detection.overall.iou.recall == 0.0
    assert r.classification is None
    assert "## Classification" not in render_markdown(r, "t")
    with pytest.raises(ValueError, match="unknown evaluation task"):
        evaluate_sequences(gt, gt, tasks=("speed",))
