"""The low-stage size gate alone: a faint merged box does not throw a confirmed track off its target.

Drone A (24x8 px) flies right at 4 px a frame. For two frames the detector sees it only merged with
a neighbour just right of it, as one faint 48x12 box (score 0.3) centred 12 px right of A; then A
is missed for four frames, and comes back with a bird 36 px ahead of it, where the merged box's
offset would have carried the track.
"""

import numpy as np

from perception.tracking import ByteTracker, TrackerConfig
from perception.types import Detection

SIZE = (640, 480)


def _det(cx: float, cy: float, w: float, h: float, score: float) -> Detection:
    return Detection(np.array([cx - w / 2, cy - h / 2, cx + w / 2, cy + h / 2]), score)


def _fly(ratio: float, merged_w: float = 48.0, merged_h: float = 12.0) -> tuple[int | None, int | None]:
    """(the ID on A's box when it is back, the ID on the bird's box then)."""
    tracker = ByteTracker(TrackerConfig(cost={"low_size_ratio": ratio}))
    id_a = id_bird = None
    for k in range(20):
        xa = 100.0 + 4 * k
        if k in (10, 11):
            dets = [_det(xa + 12, 100, merged_w, merged_h, 0.3)]
        elif 12 <= k <= 15:
            dets = []
        elif k == 16:
            dets = [_det(xa, 100, 24, 8, 0.9), _det(xa + 36, 100, 24, 8, 0.9)]
        else:
            dets = [_det(xa, 100, 24, 8, 0.9)]
        out = tracker.update(dets, None, k / 10, SIZE)
        if k == 16:
            for t in out:
                cx = (t.box[0] + t.box[2]) / 2
                if abs(cx - xa) < 4:
                    id_a = t.track_id
                elif abs(cx - xa - 36) < 4:
                    id_bird = t.track_id
    return id_a, id_bird


def test_a_faint_merged_box_is_refused_and_the_track_coasts_to_its_own_target():
    id_a, id_bird = _fly(ratio=1.5)
    assert id_a == 1 and id_bird != 1


def test_without_it_the_merged_box_carries_the_track_onto_the_bird():
    id_a, id_bird = _fly(ratio=0.0)
    assert id_a != 1 and id_bird == 1


def test_a_faint_box_of_the_track_s_own_size_is_still_taken():
    """Offset the same, size the same as A's: the gate does not act, the outcome is unchanged."""
    assert _fly(ratio=1.5, merged_w=24.0, merged_h=8.0) == _fly(ratio=0.0, merged_w=24.0, merged_h=8.0)
