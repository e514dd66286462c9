"""The drift gate alone: a target that drifts slowly against the world, left behind by a pan and
found again when the camera pans back, comes back farther from its carried exit point than the
fixed re-entry gate; the gate grown by its drift since it left gives it its ID back."""

import numpy as np

from perception.tracking import ByteTracker, TrackerConfig
from perception.types import Detection, Homography

SIZE = (360, 360)
PAN_FRAMES = 55  # frames the camera pans away before it pans back


def _det(cx: float, cy: float, size: float = 10.0, score: float = 0.9) -> Detection:
    h = size / 2
    return Detection(np.array([cx - h, cy - h, cx + h, cy + h]), score)


def _shift(dx: float) -> Homography:
    m = np.eye(3)
    m[0, 2] = dx
    return Homography(m, "imu+flow", 1.0)


def _away_and_back(drift_gate: float) -> tuple[list[int], float]:
    """The camera pans at 20 px a frame, then back; the target drifts 2 px a frame against the
    world. Returns the IDs reported on it, in order, and how far (px) it came back from where the
    camera motion carried its exit point."""
    tracker = ByteTracker(TrackerConfig(reentry={"drift_gate": drift_gate}))
    ids: list[int] = []
    cam, exit_world, back_offset = 0.0, None, float("nan")
    for k in range(130):
        step = 20.0 if k <= PAN_FRAMES else -20.0
        if k:
            cam += step
        world_x = 100.0 + 2.0 * k
        x = world_x - cam
        dets = [_det(x, 180)] if 5 < x < SIZE[0] - 5 else []
        if not dets and exit_world is None and k:
            exit_world = world_x - 2.0  # where it was last seen, in the world
        if dets and exit_world is not None and np.isnan(back_offset):
            back_offset = world_x - exit_world
        out = tracker.update(dets, _shift(-step) if k else None, k / 10, SIZE)
        ids += [t.track_id for t in out if t.track_id not in ids[-1:]]
    return ids, back_offset


def test_the_gate_grown_by_the_drift_gives_the_id_back():
    ids, offset = _away_and_back(drift_gate=1.0)
    assert offset > 0.3 * float(np.hypot(*SIZE))  # beyond the fixed gate
    assert ids == [ids[0]]


def test_without_it_the_target_comes_back_under_a_new_id():
    ids, _ = _away_and_back(drift_gate=0.0)
    assert len(ids) == 2 and ids[0] != ids[1]
