"""The heir match's size gate alone: a target back in view whose first box is a part of it (a sliver
the detector finds as it enters) still takes its own ID back; a much bigger newcomer does not."""

import numpy as np

from perception.tracking import ByteTracker, TrackerConfig
from perception.types import Detection

SIZE = (360, 360)
FPS = 10.0


def _det(cx: float, cy: float, w: float, h: float, score: float = 0.9) -> Detection:
    return Detection(np.array([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2]), score)


def _run(smaller_size_ratio: float, first: tuple[float, float], then: tuple[float, float]) -> list[list[int]]:
    """An 18x6 target leaves a still view by the right edge, is gone 2 s (past the re-entry window,
    so only an heir can take its ID) and comes back by the same edge: first as a ``first``-sized box,
    then at ``then``."""
    cfg = TrackerConfig(reentry={"max_s": 0.5, "smaller_size_ratio": smaller_size_ratio})
    tracker = ByteTracker(cfg)
    out = []
    for k in range(45):
        if k < 12:
            dets = [_det(300 + 5 * k, 150, 18, 6)]  # 300 .. 355: out by the right edge
        elif k < 32:
            dets = []
        elif k == 32:
            dets = [_det(352, 150, *first)]
        else:
            dets = [_det(350 - 4 * (k - 33), 150, *then)]
        out.append([t.track_id for t in tracker.update(dets, None, k / FPS, SIZE)])
    return out


def test_a_target_back_as_a_sliver_first_keeps_its_id():
    ids = _run(3.5, first=(5, 2), then=(18, 6))  # sqrt-area 3.3x smaller than it left
    assert ids[5] == [1]
    assert ids[20] == []
    assert all(frame == [1] for frame in ids[33:])


def test_with_the_gate_the_same_both_ways_the_sliver_starts_a_new_id():
    ids = _run(0.0, first=(5, 2), then=(18, 6))  # max_size_ratio 3 both ways
    assert ids[5] == [1]
    assert ids[33] and ids[33] != [1]


def test_a_newcomer_many_times_bigger_gets_its_own_id():
    ids = _run(3.5, first=(70, 24), then=(70, 24))  # 3.9x bigger: the larger side's gate holds
    assert ids[5] == [1]
    assert ids[33] and ids[33] != [1]
