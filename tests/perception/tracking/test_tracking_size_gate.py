"""Size memory's gate alone: a small target's track does not take the box of a much bigger
look-alike that passes over it while the small one goes undetected."""

import numpy as np

from perception.tracking import ByteTracker, TrackerConfig
from perception.types import Detection

SIZE = (360, 360)
FPS = 10.0


def _det(cx: float, cy: float, size: float) -> Detection:
    h = size / 2
    return Detection(np.array([cx - h, cy - h, cx + h, cy + h]), 0.9)


def _crossing(max_size_ratio: float | None) -> tuple[list[list[int]], list[list[int]]]:
    """A 4 px target flies right along y = 180. At frame 14 a 28 px one appears just in front of
    it (it comes out from behind a cloud) and flies down and left; for three frames the small one is
    hidden in its box. Returns the IDs on the small and on the big target, frame by frame."""
    memory = {} if max_size_ratio is None else {"max_size_ratio": max_size_ratio}
    tracker = ByteTracker(TrackerConfig(memory=memory))
    small_ids, big_ids = [], []
    for k in range(30):
        xs = 120 + 4 * k
        dets = []
        if k >= 14:
            dets.append(_det(180 + 2 - 3 * (k - 14), 183 + 2 * (k - 14), 28.0))
        if not 14 <= k < 17:
            dets.append(_det(xs, 180, 4.0))
        tracks = tracker.update(dets, None, k / FPS, SIZE)
        small_ids.append([t.track_id for t in tracks if t.box[2] - t.box[0] < 9])
        big_ids.append([t.track_id for t in tracks if t.box[2] - t.box[0] >= 9])
    return small_ids, big_ids


def test_the_small_track_waits_out_the_crossing_and_keeps_its_id():
    small, big = _crossing(max_size_ratio=None)  # the default gate
    (s,) = small[10]
    assert all(f in ([], [s]) for f in small) and all(f == [s] for f in small[18:])
    assert big[20] and s not in {i for f in big for i in f}


def test_without_the_gate_the_small_track_takes_the_big_box():
    small, big = _crossing(max_size_ratio=0.0)
    (s,) = small[10]
    assert big[14] == [s]  # the hidden small target's track jumped onto the newcomer
    assert s not in small[20]
