"""The lost penalty alone: in a crossing, the box between a track seen last frame and one that
coasted through a miss goes to the one seen last frame."""

import numpy as np

from perception.tracking import ByteTracker, TrackerConfig
from perception.types import Detection

SIZE = (360, 360)


def _det(cx: float, cy: float, size: float = 10.0, score: float = 0.9) -> Detection:
    h = size / 2
    return Detection(np.array([cx - h, cy - h, cx + h, cy + h]), score)


def _crossing(lost_penalty: float) -> tuple[int, int, int]:
    """A hovers at x=100; B flies towards it at 1 px a frame, is missed one frame as it reaches A,
    and the next frame has one box, 5 px from A and 4 px from where B coasts to (the two seen as
    one). Returns (A's ID, B's ID, the ID on that box)."""
    tracker = ByteTracker(TrackerConfig(cost={"lost_penalty": lost_penalty}))
    ids = {}
    for k in range(10):
        out = tracker.update([_det(100, 100), _det(80 + k, 100)], None, k / 10, SIZE)
        ids = {round(float(t.box[0] + t.box[2]) / 2): t.track_id for t in out}
    a, b = ids[100], ids[89]
    tracker.update([_det(100, 100)], None, 1.0, SIZE)  # B missed
    out = tracker.update([_det(95, 100)], None, 1.1, SIZE)
    (on_box,) = [t.track_id for t in out]
    return a, b, on_box


def test_the_track_seen_last_frame_keeps_the_shared_box():
    a, b, on_box = _crossing(lost_penalty=0.1)
    assert a != b
    assert on_box == a


def test_without_it_the_coasting_track_takes_the_box():
    a, b, on_box = _crossing(lost_penalty=0.0)
    assert on_box == b
