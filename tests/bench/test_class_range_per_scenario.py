"""bench/class_range.py: per-track class counts per scenario and true class (what X1-X3 must get right)."""

from __future__ import annotations

from types import SimpleNamespace as NS

from bench.class_range import class_and_range


def _box(frame, tid, label, x):
    return NS(frame=frame, track_id=tid, label=label, box=(x, 10.0, x + 10.0, 20.0), distance_m=None)


def test_each_scenario_counts_right_tracks_per_true_class():
    gt = NS(
        boxes=[_box(f, 1, "drone", 0.0) for f in range(5)]
        + [_box(f, 2, "helicopter", 50.0) for f in range(5)]
    )
    # The drone's track reads "drone"; the helicopter's track reads "drone" until its last frame.
    pred = NS(
        boxes=[_box(f, 7, "drone", 0.0) for f in range(5)]
        + [_box(f, 8, "drone", 50.0) for f in range(4)]
        + [_box(4, 8, "helicopter", 50.0)]
    )
    out = class_and_range([NS(name="X3", gt=gt, pred=pred)])
    assert out["per_scenario"]["X3"] == {
        "tracks": 2,
        "right": 2,
        "per_class": {"drone": [1, 1], "helicopter": [1, 1]},
    }
    pred.boxes[-1] = _box(4, 8, "drone", 50.0)  # the last label counts
    out = class_and_range([NS(name="X3", gt=gt, pred=pred)])
    assert out["per_scenario"]["X3"]["per_class"] == {"drone": [1, 1], "helicopter": [0, 1]}
    assert out["class_f1"]["helicopter"] == 0.0 and out["tracks_right"] == 1
