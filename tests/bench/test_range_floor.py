"""bench/range_floor.py and the floor of bench/class_range.py: the range error split into the class's
size spread, the box's bias and jitter, on a target whose size and range are known."""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pytest

from bench.class_range import class_and_range
from bench.range_floor import ScenarioRun, best_constant_error, cell_stats, scenario_rows, table
from evaluation import EvalBox, Sequence
from perception.geometry import GeometryConfig
from perception.types import CameraIntrinsics

W = H = 360
HFOV = 0.6
INTR = CameraIntrinsics.from_hfov(W, H, HFOV)
PRIOR_M = 0.8  # the geometry's drone prior below
SIZE_M = 1.0  # the target is a quarter larger than its class's prior


def _geo() -> GeometryConfig:
    return GeometryConfig(size_priors={"drone": {"size_m": PRIOR_M, "sigma_rel": 0.3}})


def _px(range_m: float) -> float:
    return 2.0 * INTR.fx * math.tan(math.atan(SIZE_M / (2.0 * range_m)))


def _run(scale: float, jitter_px: float, n: int = 40) -> ScenarioRun:
    """A drone receding from 40 to 60 m; the tracker's box ``scale`` times its true extent, +-jitter
    on alternate frames."""
    gt, pred = [], []
    for f in range(n):
        r = 40.0 + 20.0 * f / (n - 1)
        w = _px(r)
        c = W / 2
        gt.append(EvalBox(f, 1, (c - w / 2, c - w / 4, c + w / 2, c + w / 4), label="drone", distance_m=r))
        pw = scale * w + jitter_px * (-1.0) ** f
        box = (c - pw / 2, c - w / 4, c + pw / 2, c + w / 4)
        pred.append(EvalBox(f, 5, box, label="drone", distance_m=PRIOR_M / (pw / INTR.fx)))
    return ScenarioRun("M2", Sequence("M2", gt, n), Sequence("M2", pred, n), W, H, 10.0, "rgb")


def test_the_floor_is_the_class_size_spread_and_the_box_adds_its_bias():
    rows = scenario_rows(_run(scale=1.2, jitter_px=0.0), _geo(), HFOV)
    s = cell_stats(rows)
    assert s["n"] == 40
    assert s["own"] == pytest.approx(0.0, abs=1e-3)  # its own size ranges it exactly
    assert s["floor"] == pytest.approx(1.0 - PRIOR_M / SIZE_M, abs=2e-3)  # the prior is 20 % small
    assert s["floor_bias"] == pytest.approx(math.log(PRIOR_M / SIZE_M), abs=2e-3)
    assert s["bias"] == pytest.approx(math.log(1.2), abs=2e-3)  # boxes 20 % too wide
    # A box 20 % wide on a prior 20 % small: range 1/3 short of the truth.
    assert s["box"] == pytest.approx(1.0 - PRIOR_M / (SIZE_M * 1.2), abs=3e-3)
    assert s["best"] == pytest.approx(0.0, abs=3e-3)  # one rescaling would fix this single target
    assert s["wrong"] == 0.0 and s["pipe_right"] == pytest.approx(s["box"], abs=3e-3)


def test_the_filter_takes_the_jitter_out_of_the_range():
    rows = scenario_rows(_run(scale=1.0, jitter_px=1.0), _geo(), HFOV)
    s = cell_stats(rows)
    assert s["jitter_box"] > 0.04  # +-1 px on 8-12 px boxes
    assert s["jitter_filt"] < s["jitter_box"] / 2
    assert s["filtered"] == pytest.approx(s["floor"], abs=0.03)  # the floor is left, not the jitter
    text = table(rows)
    assert "| **drone** | all | 40 |" in text and "right-class tracks (40 pairs)" in text


def test_best_constant_error_is_the_lowest_any_rescaling_reaches():
    # Ranges 1x, 2x and 4x the truth: scaled by 2/3 two of them are a third off (the median).
    true = np.array([10.0, 10.0, 10.0])
    assert best_constant_error(list(true * [1.0, 2.0, 4.0]), list(true)) == pytest.approx(1 / 3, abs=0.01)


def test_class_and_range_reports_the_floor_per_class():
    rec = _run(scale=1.2, jitter_px=0.0)
    sigma = {(b.frame, b.track_id): 0.3 * b.distance_m for b in rec.pred.boxes}
    run = SimpleNamespace(name=rec.name, gt=rec.gt, pred=rec.pred, range_sigma=sigma)
    out = class_and_range([run], _geo(), INTR)
    floor = out["range_floor_right_class_per_class"]["drone"]
    assert floor == pytest.approx(1.0 - PRIOR_M / SIZE_M, abs=2e-3)
    assert out["range_median_rel_error_right_class_per_class"]["drone"] == pytest.approx(
        1.0 - PRIOR_M / (SIZE_M * 1.2), abs=3e-3
    )
    assert class_and_range([run])["range_floor_right_class"] is None  # no geometry, no floor


def test_the_accuracy_table_prints_each_class_error_beside_its_floor():
    from bench.accuracy import class_range_table

    rec = _run(scale=1.2, jitter_px=0.0)
    sigma = {(b.frame, b.track_id): 0.3 * b.distance_m for b in rec.pred.boxes}
    run = SimpleNamespace(name=rec.name, gt=rec.gt, pred=rec.pred, range_sigma=sigma)
    md = class_range_table({"rgb": {"class_range": class_and_range([run], _geo(), INTR)}})
    assert "floor (true box and class)" in md
    assert "| 20.0 % |" in md  # the overall floor: the prior is 20 % small
    assert "drone 33.3 % (floor 20.0 %)" in md  # 20 % wide boxes on it: a third short


def test_the_command_reads_a_tracker_recording_and_prints_a_line_per_file(tmp_path, capsys):
    from bench.range_floor import main
    from bench.tracker_replay import Recording, save

    rec = _run(scale=1.2, jitter_px=0.0)
    inputs = [([], None, f / 10.0, (W, H)) for f in range(40)]
    path = tmp_path / "rec.pkl"
    save({"M2": Recording("M2", inputs, rec.gt, None, rec.pred, {"modality": "rgb", "fps": 10.0})}, path)
    assert main([str(path), "--per-file", "--set", "geometry.size_priors.drone.size_m=0.8"]) == 0
    out = capsys.readouterr().out
    assert "| **drone** | all | 40 |" in out
    assert f"{path}: right-class tracks (40 pairs)" in out and "floor 20.0 %" in out
