"""Re-entry alone: the size an exited track is expected back at. A prediction stretched by a sharp
warp is not a size: past ``exit_size_max_ratio`` times the track's typical detected size, the
typical size is kept, so the size gate of the re-entry match does not refuse the track's return."""

import numpy as np

from perception.tracking.config import MotionConfig, ReentryConfig
from perception.tracking.policies.heir_match import exit_point, match_reentries
from perception.tracking.policies.reentry import ReentryPolicy
from perception.tracking.state import TrackRecord, xyxy_to_cxcywh
from perception.types import TrackState

SIZE = (360, 360)


def _exit_size(box: list[float], ratio: float = 5.0) -> tuple[float, float]:
    """Exit a track of typical size 8x3 px at predicted ``box`` (touching the left border)."""
    policy = ReentryPolicy(ReentryConfig(exit_size_max_ratio=ratio), MotionConfig())
    t = TrackRecord(1, TrackState.LOST, 0.9)
    for _ in range(5):
        t.memory.add_size(8.0, 3.0)
    b = np.array(box, dtype=float)
    means = np.zeros((1, 8))
    means[0, :4] = xyxy_to_cxcywh(b[None])[0]
    policy.on_exit(t, 0, means, b, exit_point(b, SIZE, 0.05), SIZE)
    return t.exit.point[2], t.exit.point[3]


def test_a_warp_stretched_prediction_leaves_the_typical_size():
    assert _exit_size([-890.0, -200.0, 890.0, 210.0]) == (8.0, 3.0)  # 1780x410 px predicted


def test_a_prediction_a_little_larger_is_kept_and_a_clipped_one_is_raised():
    assert _exit_size([0.0, 100.0, 12.0, 104.0]) == (12.0, 4.0)  # 1.5x: a nearer target, kept
    assert _exit_size([0.0, 100.0, 2.0, 103.0]) == (8.0, 3.0)  # cut by the border: the typical size


def test_with_the_stretched_size_the_track_could_not_come_back():
    det = np.array([[40.0, 100.0, 8.0, 3.0]])  # its own size, near where it left
    for ratio, expected in ((5.0, [(0, 0)]), (0.0, [])):
        w, h = _exit_size([-890.0, -200.0, 890.0, 210.0], ratio)
        exits = np.array([[0.0, 100.0, w, h]])
        warped = np.array([[np.nan, np.nan, w, h]])
        assert match_reentries(det, warped, exits, SIZE, 0.3) == expected
