"""Accuracy and ablation harness: an oracle detector (the GT boxes) must score well through the real
tracker, and every table/report the benchmark promises must be written."""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.config import load_app_config
from app.runtime.build import NoClassifier
from app.runtime.pipeline import Pipeline
from bench import ablation, accuracy
from perception.egomotion import EgoMotionEstimator
from perception.geometry import TargetGeometry
from perception.tracking import ByteTracker
from perception.types import Detection


class Oracle:
    """Detections = this frame's GT boxes (filled by the source wrapper below)."""

    gt: dict[int, list] = {}

    def detect(self, frame):
        return [Detection(np.array(g.box, float), 0.9) for g in self.gt.get(frame.seq, [])]


@pytest.fixture
def oracle(monkeypatch):
    real_source = accuracy.SimSource

    class TappedSource(real_source):
        def __iter__(self):
            for item in super().__iter__():
                Oracle.gt[item.frame.seq] = item.gt
                yield item

    def pipeline(cfg, modality, warnings=None):
        return Pipeline(
            EgoMotionEstimator(cfg.egomotion),
            Oracle(),
            ByteTracker(cfg.tracker),
            NoClassifier(),
            TargetGeometry(cfg.geometry),
        )

    monkeypatch.setattr(accuracy, "SimSource", TappedSource)
    monkeypatch.setattr(accuracy, "build_pipeline", pipeline)
    return load_app_config()


def test_accuracy_benchmark_scores_an_oracle_highly_and_writes_reports(oracle, tmp_path):
    data, md = accuracy.run(
        oracle, tmp_path, scenarios=["S1"], duration_s=1.0, modalities=("rgb", "thermal"), plots=False
    )
    for m in ("rgb", "thermal"):
        o = data["results"][m]["overall"]
        assert o["Recall"] > 0.9 and o["HOTA"] > 50 and o["IDs"] == 1
        report = json.loads((tmp_path / "accuracy" / m / "report.json").read_text())
        assert report["sequences"] == ["S1"]
        assert (tmp_path / "accuracy" / m / "report.md").is_file()
    assert "| rgb |" in md and "PASS" in md  # an oracle clears the bars
    assert "Stationary" in md  # the thesis's Description / Camera columns


def test_ablation_reports_every_cue_set(oracle):
    data, md = ablation.run(oracle, scenarios=["M1"], duration_s=0.6)
    assert set(data["results"]) == {"none", "flow", "imu", "imu+flow"}
    for r in data["results"].values():
        assert 0.0 <= r["overall"]["HOTA"] <= 100.0 and set(r["per_sequence"]) == {"M1"}
    assert md.count("\n| ") == 5  # header + one row per cue set


def test_ablation_can_hand_the_pipeline_a_late_held_attitude(oracle):
    from sim_fixtures.sensor import AttitudeErrors

    errors = AttitudeErrors(latency_s=0.03, rate_hz=50.0)
    data, md = ablation.run(oracle, scenarios=["M1"], duration_s=0.4, attitude_errors=errors)
    assert "30 ms late, held at 50 Hz" in md and data["attitude_errors"]["rate_hz"] == 50.0
    _, md_exact = ablation.run(oracle, scenarios=["M1"], duration_s=0.4)
    assert "exact attitude" in md_exact


def test_bench_refuses_a_negative_attitude_error_naming_the_flag(capsys):
    from app.cli import main

    assert main(["bench", "ablation", "--attitude-latency-ms", "-5", "--scenarios", "M1"]) != 0
    assert "--attitude-latency-ms" in capsys.readouterr().err
    # The same bounds as the config keys they stand for: over 1 s of latency, or a non-finite rate.
    assert main(["bench", "ablation", "--attitude-latency-ms", "2000", "--scenarios", "M1"]) != 0
    err = capsys.readouterr().err
    assert "--attitude-latency-ms 2000" in err and "sim_attitude_latency_s" in err and "less than" in err
    assert main(["bench", "ablation", "--attitude-rate-hz", "inf", "--scenarios", "M1"]) != 0
    assert "finite" in capsys.readouterr().err


def test_a_config_refuses_a_non_finite_attitude_error_naming_the_key(tmp_path):
    import pytest

    from app.config import load_app_config
    from app.errors import ConfigError

    bad = tmp_path / "bad.yaml"
    bad.write_text("source:\n  sim_attitude_rate_hz: .inf\n")
    with pytest.raises(ConfigError, match="source.sim_attitude_rate_hz"):
        load_app_config(bad)


def test_accuracy_and_ablation_render_another_instance_of_the_suite_with_a_seed(oracle, tmp_path):
    boxes = {}
    for seed in (0, 1):
        data, md = accuracy.run(
            oracle, tmp_path, scenarios=["S1"], duration_s=0.3, modalities=("rgb",), plots=False, seed=seed
        )
        boxes[seed] = [tuple(g.box) for g in Oracle.gt[0]]
        assert data["seed"] == seed and (f"seed {seed}" in md) == (seed != 0)
    assert boxes[0] and boxes[1] and boxes[0] != boxes[1]  # another drone path, not a relabelled one
    data, md = ablation.run(oracle, scenarios=["M1"], duration_s=0.3, seed=2)
    assert data["seed"] == 2 and "seed 2" in md.split("\n")[0]


def test_bench_refuses_a_negative_seed(capsys):
    from app.cli import main

    with pytest.raises(SystemExit):
        main(["bench", "accuracy", "--seed", "-1"])
    assert "--seed" in capsys.readouterr().err
