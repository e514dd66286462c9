"""``bench.tracker_speed_peers``: every tracker is timed under every condition, what runs between two
calls does not change what the tracker reports, and the idle condition really gives the core away."""

from __future__ import annotations

import time

import pytest

from app.config import load_app_config
from bench import tracker_speed_peers as speed
from bench.tracker_alone import WARMUP, scene
from bench.trackers import Ours


def test_what_runs_between_calls_does_not_change_the_tracks():
    cfg = load_app_config(None, {"runtime": {"progress": False}}).tracker
    frames = scene(6, WARMUP + 10)
    encoder_calls = []

    class Encoder:
        def embed(self, crops):
            encoder_calls.append(len(crops))

    reported = []
    for condition in speed.CONDITIONS:
        between = speed.gap_work(condition, 6, 1.0, Encoder())
        p50, last = speed.time_tracker(Ours(cfg, 30.0), frames, between)
        reported.append([(i, box.tolist(), score) for i, box, score in last])
        assert p50 > 0
    assert all(r == reported[0] for r in reported) and len(reported[0]) == 6
    assert encoder_calls == [6] * len(frames)  # one crop per target, before every call


def test_idle_sleeps_spin_keeps_the_core_and_unknown_names_are_refused():
    for condition in ("idle", "spin"):
        t0, c0 = time.perf_counter(), time.thread_time()
        speed.gap_work(condition, 1, 20.0, None)()
        wall, cpu = time.perf_counter() - t0, time.thread_time() - c0
        assert wall >= 0.019
        assert (cpu > 0.5 * wall) == (condition == "spin")  # asleep gives the core away, spinning keeps it
    with pytest.raises(ValueError, match="unknown condition"):
        speed.gap_work("busy", 1, 1.0, None)
    with pytest.raises(ValueError, match="needs the classifier"):
        speed.gap_work("encoder", 1, 1.0, None)
    with pytest.raises(ValueError, match="unknown peer"):
        speed.factories(load_app_config(None, {}).tracker, ["no such tracker"])


def test_the_table_has_a_row_per_tracker_and_a_column_per_condition(capsys):
    times, tracks = speed.run(4, 3, 1, 0.5, [], conditions=("back-to-back", "idle"))
    assert list(times) == ["ours"] and list(times["ours"]) == ["back-to-back", "idle"]
    assert tracks["ours"] == 4
    md = speed.table(times, tracks)
    assert md.splitlines()[0] == "| tracker | tracks | back-to-back µs | idle µs |"
    assert md.splitlines()[2].startswith("| ours | 4 |")
