"""Re-entry after a jump of the view: while the view settles, candidates are not ranked by
appearance (the first boxes of a sliding view are smeared, and so is their contrast)."""

import numpy as np

from perception.tracking import ByteTracker, TrackerConfig
from perception.types import Detection, Homography

SIZE = (360, 360)
LOOK_A, LOOK_B = np.array([1.0, 0.0]), np.array([0.0, 1.0])


def _det(cx: float, cy: float, look: np.ndarray) -> Detection:
    return Detection(np.array([cx - 6, cy - 3, cx + 6, cy + 3]), 0.9, embedding=look)


def _shift(dx: float) -> Homography:
    m = np.eye(3)
    m[0, 2] = dx
    return Homography(m, "imu+flow", 1.0)


def _jump_and_back(while_settling: bool) -> tuple[set[str], set[str]]:
    """Drones A (x=100) and B (x=250) hover with distinct looks; the view jumps 300 px away for a
    frame and back, and they are seen again 40 px nearer each other (where the carried points put
    them is never exact: parallax, a moving mount), too far for the ordinary association and left
    to the re-entry match. On the first two frames back each box carries the other's look (smeared).
    Returns which drone's IDs from before the jump ("a", "b" or "new") are reported at A's place
    and at B's place after it."""
    cfg = TrackerConfig(reentry={"appearance_while_settling": while_settling})
    tracker = ByteTracker(cfg)
    on_a, on_b, before = set(), set(), {}
    for k in range(20):
        H = None  # noqa: N806
        dets = [_det(100, 150, LOOK_A), _det(250, 150, LOOK_B)]
        if k == 10:
            H, dets = _shift(300.0), []  # noqa: N806
        elif k == 11:
            H = _shift(-300.0)  # noqa: N806
        if k >= 11:
            smeared = k in (11, 12)
            dets = [
                _det(140, 150, LOOK_B if smeared else LOOK_A),
                _det(210, 150, LOOK_A if smeared else LOOK_B),
            ]
        for t in tracker.update(dets, H, k / 10, SIZE):
            cx = float(t.box[0] + t.box[2]) / 2
            if k < 10:
                before[t.track_id] = "a" if abs(cx - 100) < 2 else "b"
            else:
                (on_a if abs(cx - 140) < 2 else on_b).add(before.get(t.track_id, "new"))
    return on_a, on_b


def test_after_a_jump_each_drone_gets_its_own_id_back_by_position():
    assert _jump_and_back(while_settling=False) == ({"a"}, {"b"})


def test_ranked_by_the_smeared_looks_the_ids_cross():
    assert _jump_and_back(while_settling=True) == ({"b"}, {"a"})
