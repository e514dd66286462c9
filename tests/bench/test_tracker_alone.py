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
