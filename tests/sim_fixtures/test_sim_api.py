"""Scenario API: determinism, modalities, suite coverage, argument errors, CLI layout."""

from __future__ import annotations

import csv
import json

import numpy as np
import pytest

from app.cli import main
from perception.types import CLASS_NAMES
from sim_fixtures.scenario import SUITE_DEFAULT, get_scenario


def test_same_seed_same_frames_different_seed_different():
    a = get_scenario("S7", seed=5, width=96, height=80, duration_s=1.0)
    b = get_scenario("S7", seed=5, width=96, height=80, duration_s=1.0)
    c = get_scenario("S7", seed=6, width=96, height=80, duration_s=1.0)
    mods = ("rgb", "thermal", "pseudo_ir")
    fa, fb, fc = a.render_frame(12, mods), b.render_frame(12, mods), c.render_frame(12, mods)
    for m in mods:
        assert fa.images[m].shape == (80, 96, 3) and fa.images[m].dtype == np.uint8
        assert np.array_equal(fa.images[m], fb.images[m])
    assert fa.gt == fb.gt
    assert not np.array_equal(fa.images["rgb"], fc.images["rgb"])
    # Frames are independent of rendering order.
    assert np.array_equal(list(a.frames(("rgb",), start=12, stop=13))[0].images["rgb"], fa.images["rgb"])


def test_frames_only_render_requested_modalities_and_metadata():
    sc = get_scenario("m2", seed=0, width=64, height=48, duration_s=0.5)
    assert sc.name == "M2" and sc.fps == 30.0 and sc.num_frames == 15
    assert sc.intrinsics.width == 64 and sc.intrinsics.height == 48
    assert abs(2 * np.arctan(32 / sc.intrinsics.fx) - 0.6) < 1e-9
    frames = list(sc.frames(modalities=("thermal",)))
    assert len(frames) == 15 and set(frames[0].images) == {"thermal"}
    th = frames[0].images["thermal"]
    assert np.array_equal(th[..., 0], th[..., 1]) and np.array_equal(th[..., 0], th[..., 2])
    assert [f.index for f in frames] == list(range(15))
    assert frames[3].timestamp == pytest.approx(0.1)


def test_suite_names_and_table_shape():
    assert SUITE_DEFAULT[:15] == [f"S{i}" for i in range(1, 9)] + [f"M{i}" for i in range(1, 8)]
    assert {"X1", "X2", "X3"} <= set(SUITE_DEFAULT)
    counts = {}
    classes = set()
    for name in SUITE_DEFAULT:
        sc = get_scenario(name, seed=0, width=64, height=64)
        assert 20.0 <= sc.duration_s <= 40.0
        drones = [t for t in sc.spec.scene.targets if t.model.class_name == "drone"]
        counts[name] = len(drones)
        classes |= {t.model.class_name for t in sc.spec.scene.targets}
    assert [counts[n] for n in ("S1", "S2", "S3", "S4", "S5", "S6", "S7", "S8")] == [1, 1, 1, 2, 2, 2, 2, 2]
    assert [counts[n] for n in ("M1", "M2", "M3", "M4", "M5", "M6", "M7")] == [1, 2, 2, 1, 2, 2, 2]
    assert classes == set(CLASS_NAMES)


@pytest.mark.parametrize(
    "kwargs, word",
    [
        ({"name": "Q9"}, "unknown scenario"),
        ({"name": "S1", "width": 4}, "image size"),
        ({"name": "S1", "hfov": 0.0}, "hfov"),
        ({"name": "S1", "duration_s": -1.0}, "duration"),
    ],
)
def test_bad_arguments_give_one_line_errors(kwargs, word):
    with pytest.raises(ValueError) as ei:
        get_scenario(**kwargs)
    assert word in str(ei.value) and "\n" not in str(ei.value)


def test_cli_errors_are_one_line(capsys, tmp_path):
    assert main(["sim", "render", "--scenario", "Z3", "--out", str(tmp_path)]) == 1
    assert main(["sim", "render", "--size", "12xq", "--out", str(tmp_path)]) == 1
    assert main(["sim", "render", "--modalities", "rgb,depth", "--out", str(tmp_path)]) == 1
    assert main(["sim", "render", "--scenario", "S1", "--noise", "-1", "--out", str(tmp_path)]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 4 and all(line.startswith("eyeinsky sim: error:") for line in err)
    assert "--noise" in err[3]
    assert not any(tmp_path.iterdir())  # nothing rendered on bad arguments


def test_cli_render_writes_the_layout(tmp_path, capsys):
    rc = main(
        [
            "sim",
            "render",
            "--scenario",
            "S8",
            "--duration",
            "0.4",
            "--size",
            "64x48",
            "--out",
            str(tmp_path),
            "--modalities",
            "rgb,thermal",
        ]
    )
    assert rc == 0
    d = tmp_path / "S8"
    assert (d / "rgb.mp4").stat().st_size > 0 and (d / "thermal.mp4").exists()
    assert not (d / "pseudo_ir.mp4").exists()
    cam = json.loads((d / "camera.json").read_text())
    assert cam["width"] == 64 and cam["height"] == 48 and cam["fps"] == 30.0
    with open(d / "telemetry.csv") as fh:
        rows = list(csv.reader(fh))
    assert rows[0][:4] == ["t", "roll", "pitch", "yaw"] and len(rows) - 1 == 21  # 0.4 s at 50 Hz
    gt_lines = (d / "gt" / "gt.txt").read_text().strip().splitlines()
    frames = {int(line.split(",")[0]) for line in gt_lines}
    assert frames and min(frames) >= 1 and max(frames) <= 12
    f = gt_lines[0].split(",")
    assert len(f) == 9 and f[7] == "1"
    side = json.loads((d / "gt.json").read_text())
    assert side["scenario"]["name"] == "S8" and len(side["frames"]) == 12
    assert "seqLength=12" in (d / "seqinfo.ini").read_text()


def test_a_lower_frame_rate_renders_the_same_motion_at_fewer_frames():
    fast = get_scenario("M2", seed=0, width=64, height=48, duration_s=2.0)
    slow = get_scenario("M2", seed=0, width=64, height=48, duration_s=2.0, fps=10.0)
    assert (fast.num_frames, slow.num_frames) == (60, 20)
    a, b = fast.render_frame(30, ("rgb",)), slow.render_frame(10, ("rgb",))
    assert a.timestamp == pytest.approx(b.timestamp) == pytest.approx(1.0)
    # Same scene at the same instant (sensor noise is drawn per frame index, so pixels differ slightly).
    assert [g.box for g in a.gt] == [g.box for g in b.gt]
    diff = np.abs(a.images["rgb"].astype(float) - b.images["rgb"].astype(float))
    assert diff.mean() < 4.0
    with pytest.raises(ValueError, match="fps"):
        get_scenario("M2", fps=0.0)
