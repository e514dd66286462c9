"""Re-entry's swept gate alone: a target the camera turned away from and back to keeps its ID when the
carried exit point has drifted out of the ordinary gate, unless another waiting track could be it."""

import numpy as np

from perception.tracking import ByteTracker, TrackerConfig
from perception.types import Detection, Homography

SIZE = (360, 360)
FPS = 10.0
PAN = 20.0  # px a frame the camera moves the world in the image
BIAS = 1.5  # px a frame the measured motion is off: the carried exit point drifts 1.5 px a frame


def _det(cx: float, cy: float, size: float = 10.0, score: float = 0.9) -> Detection:
    h = size / 2
    return Detection(np.array([cx - h, cy - h, cx + h, cy + h]), score)


def _camera(k: int) -> float:
    """Camera position along the pan: away for 60 frames, then back as far."""
    return PAN * k if k <= 60 else PAN * (120 - k)


def _run(gate_per_sweep: float, targets: list[tuple[float, float]], back: int) -> list[list[int]]:
    """World-fixed targets at image (x, y) when the camera is at 0; the camera pans away (they leave
    by the left edge) and back (they come back by the same edge from frame ~115 on), with a
    measured motion slightly off, so their carried exit points come back ~170 px beside them (over
    the ordinary 0.3-diagonal gate). Only target ``back`` is detected once it is back."""
    tracker = ByteTracker(TrackerConfig(reentry={"gate_per_sweep": gate_per_sweep}))
    out = []
    for k in range(131):
        step = _camera(k) - _camera(k - 1) if k else 0.0
        dets = []
        for j, (x, y) in enumerate(targets):
            u = x - _camera(k)
            if 5 < u < 355 and (k < 30 or j == back):
                dets.append(_det(u, y))
        h = Homography(np.array([[1.0, 0, -step + BIAS], [0, 1.0, 0], [0, 0, 1.0]]), "imu")
        out.append([t.track_id for t in tracker.update(dets, h, k / FPS, SIZE)])
    return out


def test_a_lone_target_back_after_a_long_sweep_keeps_its_id():
    ids = _run(0.05, [(120.0, 180.0)], back=0)
    assert ids[3] == [1]
    assert ids[10] == []  # left by the left edge
    assert ids[125] == [1]  # back after ~5 diagonals of sweep: its own ID
    assert {i for frame in ids for i in frame} == {1}


def test_without_it_the_drifted_exit_point_misses_the_target():
    ids = _run(0.0, [(120.0, 180.0)], back=0)
    assert ids[3] == [1]
    assert ids[125] and ids[125] != [1]  # a new ID: the carried point is out of the ordinary gate


def test_two_waiting_tracks_in_the_widened_gate_claim_nothing():
    """Two targets left together; one comes back. Its drifted cue is no ground to say which."""
    ids = _run(0.05, [(120.0, 150.0), (150.0, 230.0)], back=1)
    assert sorted(ids[3]) == [1, 2]
    assert ids[130] and ids[130][0] not in (1, 2)
