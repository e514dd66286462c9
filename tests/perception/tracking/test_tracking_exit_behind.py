"""Re-entry's camera-fixed exit cue alone: once the camera has turned more than 90 degrees away from
where a track left (its carried exit point behind the camera), the edge it left by is no cue of it,
even after the camera turns part of the way back."""

import math

import numpy as np

from perception.tracking import ByteTracker, TrackerConfig
from perception.types import Detection, Homography

SIZE = (360, 360)
FPS = 10.0
F_PX = 180.0 / math.tan(0.3)  # a 0.6-rad horizontal field of view
K = np.array([[F_PX, 0.0, 180.0], [0.0, F_PX, 180.0], [0.0, 0.0, 1.0]])


def _det(cx: float, cy: float, score: float = 0.9) -> Detection:
    return Detection(np.array([cx - 6, cy - 3, cx + 6, cy + 3]), score)


def _yaw(deg: float) -> Homography:
    """The camera turning ``deg`` to the right (the world moves left in the image)."""
    a = math.radians(-deg)
    r = np.array([[math.cos(a), 0.0, math.sin(a)], [0.0, 1.0, 0.0], [-math.sin(a), 0.0, math.cos(a)]])
    return Homography(K @ r @ np.linalg.inv(K), "imu+flow", 1.0)


def _run(ends_behind: bool) -> tuple[int, int]:
    """Drone A flies out by the left edge of a still camera (so it keeps the edge as a cue); the
    camera then turns 108 degrees right, which carries A's exit point behind it, and 42 degrees back,
    which brings that point in front again, 83 degrees left of the optical axis. Drone B then enters
    by the same left edge, 2.8 s after A left. Returns (A's ID, the ID reported on B)."""
    cfg = TrackerConfig(reentry={"exit_camera_ends_behind": ends_behind})
    tracker = ByteTracker(cfg)
    ids_a, ids_b = set(), set()
    k = 0

    def step(dets, h):
        nonlocal k
        out = tracker.update(dets, h, k / FPS, SIZE)
        k += 1
        return out

    for j in range(12):  # A: 64 .. 9 px, out by the left edge
        ids_a |= {t.track_id for t in step([_det(64 - 5 * j, 150)], None)}
    for _ in range(3):  # gone, camera still
        step([], None)
    for _ in range(18):
        step([], _yaw(6.0))
    for _ in range(7):
        step([], _yaw(-6.0))
    for j in range(8):  # B: in by the left edge
        ids_b |= {t.track_id for t in step([_det(4 + 5 * j, 152)], None)}
    assert len(ids_a) == 1 and len(ids_b) == 1
    return ids_a.pop(), ids_b.pop()


def test_a_newcomer_at_the_edge_after_the_camera_turned_away_gets_a_new_id():
    a, b = _run(ends_behind=True)
    assert b != a


def test_without_it_the_newcomer_takes_the_id_of_the_track_that_left_there():
    a, b = _run(ends_behind=False)
    assert b == a
