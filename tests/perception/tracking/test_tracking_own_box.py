"""Own-box protection alone: a track whose own box scores low for a frame keeps it against a
high-score look-alike of another size 12 px away, which BYTE's high stage would hand it."""

import numpy as np

from perception.tracking import ByteTracker, TrackerConfig
from perception.types import Detection

SIZE = (360, 360)


def _det(cx: float, cy: float, w: float, h: float, score: float) -> Detection:
    return Detection(np.array([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2]), score)


def _fly(ratio: float, small_w: float = 10.0, small_h: float = 3.0) -> tuple[list[int], list[float]]:
    """Drone A (30x9 px) and a look-alike B (``small_w`` x ``small_h``) 12 px below it fly right at
    5 px a frame. B's boxes score 0.55 (high, but too low to start a track), A's 0.9, except on
    frames 10 and 11 where A's own box scores 0.45 (low). Returns the IDs reported on A's box each
    frame and the centre y of A's track each frame."""
    # No persistent births: B, seen steadily at 0.55, would be born as its own track and take its
    # box from the high stage before A's could be handed it.
    tracker = ByteTracker(TrackerConfig(cost={"own_box_ratio": ratio}, births={"persistent": False}))
    ids, ys = [], []
    for k in range(20):
        x = 60.0 + 5 * k
        score_a = 0.45 if k in (10, 11) else 0.9
        dets = [_det(x, 100, 30, 9, score_a), _det(x, 112, small_w, small_h, 0.55)]
        out = tracker.update(dets, None, k / 10, SIZE)
        tracks = [t for t in out if t.track_id == 1]
        if tracks:
            ids.append(1)
            ys.append(float(tracks[0].box[1] + tracks[0].box[3]) / 2)
        else:
            ids.append(0)
            ys.append(float("nan"))
    return ids, ys


def test_a_track_keeps_its_own_low_score_box_against_a_high_score_look_alike():
    ids, ys = _fly(ratio=1.7)
    assert ids[1:] == [1] * 19  # reported on every frame from its confirmation
    assert np.allclose(ys[1:], 100.0)  # always on A's own box, never on B's


def test_without_it_bytes_high_stage_hands_the_track_to_the_look_alike():
    _, ys = _fly(ratio=0.0)
    assert abs(ys[10] - 112.0) < 1.0  # frame 10: the track took B's box


def test_a_look_alike_of_the_same_size_is_left_to_the_ordinary_association():
    """The rule acts only on a box of another size: between two boxes of A's size, the high stage's
    choice stands (the rule is no general preference for low boxes)."""
    _, with_rule = _fly(ratio=1.7, small_w=30.0, small_h=9.0)
    _, without = _fly(ratio=0.0, small_w=30.0, small_h=9.0)
    assert np.allclose(with_rule, without, equal_nan=True)
