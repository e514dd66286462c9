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


def _two_leave_one_back(edge_max_size_ratio: float) -> list[list[int]]:
    """A near target (16 px) and a far one (5 px) leave a panning view by the right edge, the far one
    first and higher up; a second later only the far one comes back, lower down, where the near one
    left. The near one's edge box is the closest cue to it by position, but it is three times the
    size."""
    cfg = TrackerConfig(reentry={"edge_max_size_ratio": edge_max_size_ratio})
    tracker = ByteTracker(cfg)
    out = []
    for k in range(40):
        dets = []
        if k < 10:
            dets.append(_det(310 + 5 * k, 130, size=5.0))  # far: 310 .. 355, out first
        if k < 16:
            dets.append(_det(280 + 5 * k, 165, size=16.0))  # near: 280 .. 355
        if k >= 26:
            dets.append(_det(356 - 4 * (k - 26), 160, size=5.0))  # the far one, back by the same edge
        out.append([t.track_id for t in tracker.update(dets, _pan(-3.0), k / FPS, SIZE)])
    return out


def test_a_smaller_target_back_where_a_bigger_one_left_gets_its_own_id_back():
    ids = _two_leave_one_back(edge_max_size_ratio=2.0)
    (near,) = ids[14]  # only the near one is still in view
    (far,) = set(ids[8]) - {near}
    assert ids[26] == []  # its first box back is no longer taken by the near one's edge box...
    assert all(frame == [far] for frame in ids[27:])  # ... and the heir match gives it its own ID


def test_without_the_size_gate_it_takes_the_bigger_ones_id():
    ids = _two_leave_one_back(edge_max_size_ratio=0.0)
    (near,) = ids[14]
    assert all(frame == [near] for frame in ids[26:])
