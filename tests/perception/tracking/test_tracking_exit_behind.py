"""Re-entry's camera-fixed exit cue alone: once the camera has turned away from where a track that
it carried out of the view left (its carried exit point more than a frame width outside the view,
or behind the camera), the edge it left by is no cue of it, even after the camera turns part of the
way back. A track that kept up with the camera keeps the edge."""

import math

import numpy as np

from perception.tracking import ByteTracker, TrackerConfig
from perception.types import Detection, Homography

SIZE = (360, 360)
FPS = 10.0
F_PX = 180.0 / math.tan(0.3)  # a 0.6-rad horizontal field of view
K = np.array([[F_PX, 0.0, 180.0], [0.0, F_PX, 180.0], [0.0, 0.0, 1.0]])
PAN_DEG = math.degrees(math.atan(12.0 / F_PX))  # 12 px a frame at the centre


def _det(cx: float, cy: float, score: float = 0.9) -> Detection:
    return Detection(np.array([cx - 6, cy - 3, cx + 6, cy + 3]), score)


def _yaw(deg: float) -> Homography:
    """The camera turning ``deg`` to the right (the world moves left in the image)."""
    a = math.radians(-deg)
    r = np.array([[math.cos(a), 0.0, math.sin(a)], [0.0, 1.0, 0.0], [-math.sin(a), 0.0, math.cos(a)]])
    return Homography(K @ r @ np.linalg.inv(K), "imu+flow", 1.0)


def _run(max_turn: float, own_px: float) -> tuple[int, int]:
    """The camera pans right at 12 px a frame while drone A flies right at ``own_px`` px a frame
    against the world: A drifts out by the left edge (at 3 px a frame the camera carried it out,
    though too fast to be held still in the world for the re-entry window; at 9 px it nearly kept
    up with the camera). The camera then turns 45 degrees on to the right, which carries A's exit
    point 900 px left of the view, and 25 degrees back, which brings it to within a frame width of
    the view but out of the newcomer's re-entry gate. Drone B then enters by the same left edge,
    1.7 s after A left. Returns (A's ID, the ID reported on B)."""
    cfg = TrackerConfig(reentry={"exit_camera_max_turn": max_turn})
    tracker = ByteTracker(cfg)
    ids_a, ids_b = set(), set()
    k = 0

    def step(dets, h):
        nonlocal k
        out = tracker.update(dets, h, k / FPS, SIZE)
        k += 1
        return out

    x = 12.0 + 14 * (12.0 - own_px)
    while x > 6:  # A, out by the left edge
        ids_a |= {t.track_id for t in step([_det(x, 150)], _yaw(PAN_DEG) if k else None)}
        x -= 12.0 - own_px
    for _ in range(3):  # gone, camera still
        step([], None)
    for _ in range(9):
        step([], _yaw(5.0))
    for _ in range(5):
        step([], _yaw(-5.0))
    for j in range(8):  # B: in by the left edge
        ids_b |= {t.track_id for t in step([_det(4 + 5 * j, 152)], None)}
    assert len(ids_a) == 1 and len(ids_b) == 1
    return ids_a.pop(), ids_b.pop()


def test_a_newcomer_at_the_edge_after_the_camera_turned_away_gets_a_new_id():
    a, b = _run(max_turn=1.0, own_px=3.0)
    assert b != a


def test_without_it_the_newcomer_takes_the_id_of_the_track_that_left_there():
    a, b = _run(max_turn=0.0, own_px=3.0)
    assert b == a


def test_a_camera_that_turned_away_less_than_the_bound_keeps_the_edge_cue():
    a, b = _run(max_turn=3.0, own_px=3.0)  # the carried point never gets 3 frame widths outside the view
    assert b == a


def test_a_track_that_kept_up_with_the_camera_keeps_the_edge_cue():
    a, b = _run(max_turn=1.0, own_px=9.0)
    assert b == a
