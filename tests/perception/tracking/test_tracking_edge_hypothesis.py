"""Re-entry's edge hypothesis alone: a target that leaves a panning view and comes back by the same
edge keeps its ID from its first box back."""

import numpy as np

from perception.tracking import ByteTracker, TrackerConfig
from perception.types import Detection, Homography

SIZE = (360, 360)
FPS = 10.0


def _det(cx: float, cy: float, size: float = 10.0, score: float = 0.9) -> Detection:
    h = size / 2
    return Detection(np.array([cx - h, cy - h, cx + h, cy + h]), score)


def _pan(dx: float) -> Homography:
    return Homography(np.array([[1.0, 0, dx], [0, 1.0, 0], [0, 0, 1.0]]), "imu")


def _run(edge_hypothesis: bool) -> list[list[int]]:
    """The camera pans at 12 px a frame while aiming loosely at its target: the target drifts out by
    the right edge, is gone for a second, and drifts back in by the same edge while the pan goes on
    (the homographies carry its world-fixed prediction 120 px to the left)."""
    cfg = TrackerConfig(reentry={"edge_hypothesis": edge_hypothesis}, memory={"size": False})
    tracker = ByteTracker(cfg)
    out = []
    for k in range(32):
        if k < 12:
            dets = [_det(300 + 5 * k, 150)]  # 300 .. 355: out by the right edge
        elif k < 22:
            dets = []
        else:
            dets = [_det(355 - 4 * (k - 22), 152)]  # back by the same edge
        out.append([t.track_id for t in tracker.update(dets, _pan(-12.0), k / FPS, SIZE)])
    return out


def test_a_track_back_by_the_edge_it_left_keeps_its_id_from_its_first_box():
    ids = _run(edge_hypothesis=True)
    assert ids[11] == [1]
    assert ids[22] == [1]  # the first frame back, before any newborn could be confirmed
    assert {i for frame in ids for i in frame} == {1}


def test_without_it_the_compensated_prediction_misses_the_first_boxes_back():
    ids = _run(edge_hypothesis=False)
    assert ids[22] == []  # its carried prediction is far to the left: only an heir brings it back
    assert ids[23] == [1]  # ... once confirmed
