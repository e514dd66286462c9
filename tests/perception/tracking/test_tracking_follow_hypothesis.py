"""The follow hypothesis alone: when the camera's motion changes sharply, a target the camera holds
in the image keeps its ID, and a target fixed in the world is still carried by the warp."""

import numpy as np

from perception.tracking import ByteTracker, TrackerConfig
from perception.tracking.motion import CameraMotionChange, HomographyTransformation
from perception.types import Detection, Homography

SIZE = (360, 360)


def _det(cx: float, cy: float, size: float = 10.0, score: float = 0.9) -> Detection:
    h = size / 2
    return Detection(np.array([cx - h, cy - h, cx + h, cy + h]), score)


def _pan(dx: float) -> Homography:
    """A camera pan: the world moves ``dx`` px a frame to the left in the image."""
    m = np.eye(3)
    m[0, 2] = -dx
    return Homography(m, "imu+flow", 1.0)


def _sharp_turn(follow: bool) -> tuple[set[int], set[int], int]:
    """The camera pans at 2 px a frame, then turns at 40 px a frame. Target F is held at x=180 by
    the camera (it follows F); target W is fixed in the world. Returns the IDs reported on F and W,
    and the number of frames after the turn on which F was reported."""
    tracker = ByteTracker(TrackerConfig(motion={"follow_hypothesis": follow}))
    on_f, on_w, after = set(), set(), 0
    wx = 300.0
    for k in range(20):
        step = 2.0 if k < 10 else 40.0
        if k:
            wx -= step
        out = tracker.update([_det(180, 100), _det(wx, 250)], _pan(step) if k else None, k / 10, SIZE)
        for t in out:
            cx = float(t.box[0] + t.box[2]) / 2
            (on_f if abs(cx - 180) < 1 else on_w).add(t.track_id)
            after += int(k >= 10 and abs(cx - 180) < 1)
        if wx < 20:
            break
    return on_f, on_w, after


def test_a_followed_target_keeps_its_id_through_a_sharp_turn():
    on_f, on_w, after = _sharp_turn(follow=True)
    assert len(on_f) == 1
    assert after == 7  # every frame from the turn until W has crossed the view
    assert len(on_w) == 1  # the world-fixed target is still carried by the warp


def test_without_it_the_followed_target_is_lost_at_the_turn():
    _, on_w, after = _sharp_turn(follow=False)
    assert after == 0  # the warp carried its track 38 px away: not reported again here
    assert len(on_w) == 1


def test_camera_motion_change_is_zero_for_a_steady_pan():
    change = CameraMotionChange()
    pts = np.array([[10.0, 20.0], [300.0, 200.0]])
    change.step(pts, HomographyTransformation(_pan(5.0).matrix))
    step, disp = change.step(pts, HomographyTransformation(_pan(5.0).matrix))
    assert np.allclose(step, 0.0)
    assert np.allclose(disp, [[-5.0, 0.0], [-5.0, 0.0]])
    # The pan stops: the world's image motion changed by +5 px in x.
    step, disp = change.step(pts, None)
    assert np.allclose(step, [[5.0, 0.0], [5.0, 0.0]])
    assert np.allclose(disp, 0.0)
