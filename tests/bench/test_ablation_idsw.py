"""``bench ablation --recordings``: the ID switches per scenario, as the mean over seeds, against the
bar of at most one (tracker replays of tiny hand-made recordings)."""

import numpy as np

from bench.ablation import run_replays
from bench.tracker_replay import Recording, save
from evaluation import EvalBox, Sequence
from perception.types import Detection

SIZE = (360, 360)


def _recording(gaps: int) -> Recording:
    """One hovering drone, detected on every frame but ``gaps`` stretches of 60 frames (6 s at
    10 fps: past every buffer of a track lost in view, so it comes back under a new ID each time)."""
    missing = {f for g in range(gaps) for f in range(20 + 80 * g, 80 + 80 * g)}
    n = 20 + 80 * gaps
    gt, inputs = [], []
    for f in range(n):
        box = (170.0, 100.0, 190.0, 110.0)
        gt.append(EvalBox(frame=f, track_id=1, box=box))
        dets = [] if f in missing else [Detection(np.array(box), 0.9)]
        inputs.append((dets, None, f / 10, SIZE))
    seq = Sequence("M1", gt, num_frames=n)
    return Recording("M1", inputs, gt=seq, detections=None, pred=Sequence("M1", [], num_frames=n))


def test_the_mean_id_switches_per_scenario_are_held_against_the_bar(tmp_path):
    save({"M1": _recording(gaps=1)}, tmp_path / "M_imuflow_s0.pkl")
    save({"M1": _recording(gaps=3)}, tmp_path / "M_imuflow_s1.pkl")
    data, md = run_replays(tmp_path)
    assert data["idsw_mean_per_scenario"] == {"M M1": 2.0}  # 1 and 3 switches
    assert data["idsw_over_bar"] == ["M M1"]
    assert "1 of 1 scenarios over 1.0" in md and "FAIL); M M1 2.0" in md


def test_one_switch_per_scenario_passes(tmp_path):
    save({"M1": _recording(gaps=1)}, tmp_path / "M_imuflow_s0.pkl")
    data, md = run_replays(tmp_path)
    assert data["idsw_mean_per_scenario"] == {"M M1": 1.0}
    assert "0 of 1 scenarios over 1.0" in md and "PASS" in md.splitlines()[-1]


def test_a_tracker_setting_from_the_command_line_reaches_the_replays(tmp_path, capsys):
    """A lost buffer longer than the 6-s gap keeps the track in the association: no switch."""
    from app.cli import main

    save({"M1": _recording(gaps=1)}, tmp_path / "M_imuflow_s0.pkl")
    assert run_replays(tmp_path)[0]["idsw_mean_per_scenario"] == {"M M1": 1.0}
    data, _ = run_replays(tmp_path, None, ["max_lost_s=10"])
    assert data["idsw_mean_per_scenario"] == {"M M1": 0.0}
    args = [
        "bench",
        "ablation",
        "--recordings",
        str(tmp_path),
        "--set",
        "max_lost_s=10",
        "--out",
        str(tmp_path / "o2"),
    ]
    assert main(args) == 0
    assert "0 of 1 scenarios over 1.0" in capsys.readouterr().out
    assert main([*args[:-2], "--set", "no_such_setting=1", "--out", str(tmp_path / "o3")]) != 0
    assert "no_such_setting" in capsys.readouterr().err
