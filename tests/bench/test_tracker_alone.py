"""``bench.tracker_alone``: the tracker alone on ``bench targets``' scene prints its table, and the
hash of its output tracks is the same on every pass (what an A/B of two trees compares)."""

from __future__ import annotations

from app.config import load_app_config
from bench import tracker_alone


def test_the_same_scene_gives_the_same_tracks_on_every_pass_and_keeps_every_target():
    cfg = load_app_config(None, {"runtime": {"progress": False}}).tracker
    frames = tracker_alone.scene(5, tracker_alone.WARMUP + 12)
    wall, cpu, first = tracker_alone.run_once(cfg, frames)
    _, _, second = tracker_alone.run_once(cfg, frames)
    assert first == second and len(wall) == len(cpu) == 12 and min(cpu) >= 0.0
    other = tracker_alone.scene(5, tracker_alone.WARMUP + 12, seed=1)
    assert tracker_alone.run_once(cfg, other)[2] != first


def test_the_table_has_a_row_per_target_count(capsys):
    assert tracker_alone.main(["--targets", "1,3", "--frames", "5", "--reps", "1"]) == 0
    out = capsys.readouterr().out
    rows = [line for line in out.splitlines() if line.startswith("| ") and not line.startswith("| targets")]
    assert [r.split("|")[1].strip() for r in rows] == ["1", "3"]


def test_steps_table_names_every_step_and_the_steps_add_up_to_the_frame(capsys):
    cfg = load_app_config(None, {"runtime": {"progress": False}}).tracker
    frames = tracker_alone.scene(4, tracker_alone.WARMUP + 8)
    rows = dict(tracker_alone.step_table(cfg, frames, reps=1))
    assert [label for _, label in tracker_alone.STEPS] == list(rows)[: len(tracker_alone.STEPS)]
    assert rows["  Kalman predict"] <= rows["1 predict"] and rows["  Kalman update"] <= rows["6 update"]
    wall, _, _ = tracker_alone.run_once(cfg, frames)
    steps = sum(rows[label] for _, label in tracker_alone.STEPS)
    assert 0 < steps < 10 * max(wall) * 1e6  # µs, the same order as a whole frame
    assert tracker_alone.main(["--targets", "2", "--frames", "3", "--reps", "1", "--steps"]) == 0
    assert "## Steps at 2 targets" in capsys.readouterr().out


def test_frames_only_draws_the_scene_frames_asked_for(monkeypatch):
    drawn, run = [], []
    monkeypatch.setattr(tracker_alone, "scene", lambda n, k, seed=0: drawn.append(k) or [[]] * k)
    monkeypatch.setattr(tracker_alone, "run_once", lambda cfg, frames, timed=True: run.append(len(frames)))
    tracker_alone.main(["--targets", "3", "--frames-only", "0", "--scene-frames", "50"])
    tracker_alone.main(["--targets", "3", "--frames-only", "40", "--scene-frames", "50"])
    assert drawn == [50, 50] and run == [tracker_alone.WARMUP, tracker_alone.WARMUP + 40]
