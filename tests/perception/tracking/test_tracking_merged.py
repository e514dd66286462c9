"""The merged-box policy alone: two drones that meet are seen as one box for a while, and each ID
comes out on its own drone when the box parts."""

import numpy as np
import pytest

from perception.tracking import ByteTracker, TrackerConfig
from perception.types import Detection, Homography

SIZE = (360, 360)
FPS = 10.0


def _det(x0: float, x1: float, y: float = 100.0, h: float = 6.0, score: float = 0.8) -> Detection:
    return Detection(np.array([x0, y - h / 2, x1, y + h / 2]), score)


def _meeting(tracker: ByteTracker, merged_frames: int = 8, part_down: float = 0.0):
    """A (20 px wide) flies right at 4 px a frame from x=100, B left at 4 px a frame from x=200; once
    their boxes touch the detector sees one box round both for ``merged_frames`` frames (the pair
    slowing as they pass, and dropping ``part_down`` px a frame, as after a collision). Then they
    part, A on the right and B on the left, and fly on. Returns (A's ID and B's ID before they met,
    the IDs on A's and B's boxes after, the tracker's states inside the merge)."""
    frame = 0
    ids_before = None
    xa, xb, y = 100.0, 200.0, 100.0
    while xb - xa > 22:
        out = tracker.update([_det(xa, xa + 20, y), _det(xb, xb + 20, y)], None, frame / FPS, SIZE)
        ids_before = {round(float(o.box[0])): o.track_id for o in out}
        xa, xb, frame = xa + 4, xb - 4, frame + 1
    a_id, b_id = ids_before.get(round(xa - 4)), ids_before.get(round(xb + 4))
    inside = []
    for _ in range(merged_frames):
        lo, hi = min(xa, xb), max(xa, xb) + 20
        tracker.update([_det(lo, hi, y, h=8)], None, frame / FPS, SIZE)
        inside.append([(r.track_id, r.state.name, r.merge is not None) for r in tracker._tracks])
        xa, xb, y, frame = xa + 1.5, xb - 1.5, y + part_down, frame + 1
    after = {}
    for _ in range(4):
        out = tracker.update([_det(xa, xa + 20, y), _det(xb, xb + 20, y)], None, frame / FPS, SIZE)
        after = {o.track_id: float(o.box[0]) for o in out}
        xa, xb, y, frame = xa + 4, xb - 4, y + part_down, frame + 1
    on_a = [k for k, x0 in after.items() if abs(x0 - (xa - 4)) < 1]
    on_b = [k for k, x0 in after.items() if abs(x0 - (xb + 4)) < 1]
    return (a_id, b_id), (on_a[0] if on_a else None, on_b[0] if on_b else None), inside


@pytest.mark.parametrize("part_down", [0.0, 6.0])
def test_each_id_comes_out_of_the_merged_box_on_its_own_drone(part_down):
    before, after, inside = _meeting(ByteTracker(), part_down=part_down)
    assert None not in before and before[0] != before[1]
    assert after == before
    # Inside the merge, one track holds the box and the other rides with it as a lost member.
    assert all(sorted(s for _, s, _ in frame) == ["CONFIRMED", "LOST"] for frame in inside)
    assert all(any(m for *_, m in frame) for frame in inside)


def test_without_it_the_pair_does_not_come_out_with_its_own_ids():
    cfg = TrackerConfig(refind={"merged": {"enabled": False}})
    before, after, inside = _meeting(ByteTracker(cfg), part_down=6.0)
    assert after != before
    assert not any(m for frame in inside for *_, m in frame)


def test_a_member_rides_at_its_holders_centre_and_is_released_after_max_s():
    cfg = TrackerConfig(refind={"merged": {"max_s": 0.45}})
    tracker = ByteTracker(cfg)
    for k in range(6):  # two drones side by side, then one box round both from frame 6 on
        tracker.update([_det(100, 120), _det(123, 143)], None, k / FPS, SIZE)
    riding = []
    for k in range(6, 14):
        tracker.update([_det(100 + k, 143 + k, h=8)], None, k / FPS, SIZE)
        rec = {r.track_id: (r, row) for row, r in enumerate(tracker._tracks)}
        member = [r for r, _ in rec.values() if r.merge is not None]
        if member:
            holder_row = rec[member[0].merge.holder.track_id][1]
            member_row = rec[member[0].track_id][1]
            assert np.allclose(tracker._means[member_row, :2], tracker._means[holder_row, :2])
            assert member[0].exit.point[:2] == pytest.approx(tuple(tracker._means[holder_row, :2]))
        riding.append(bool(member))
    # Inside from frame 6 (noted then), released once it has ridden longer than 0.45 s.
    assert riding == [True, True, True, True, True, False, False, False]


def test_a_box_that_part_covers_a_lost_track_does_not_make_it_a_member():
    tracker = ByteTracker(TrackerConfig(refind={"merged": {"min_cover": 0.6}}))
    for k in range(6):
        tracker.update([_det(100, 120), _det(140, 160)], None, k / FPS, SIZE)
    # B is missed; A's box grows over a third of B's predicted box only.
    tracker.update([_det(100, 147)], None, 0.6, SIZE)
    assert all(r.merge is None for r in tracker._tracks)


def test_alone_it_keeps_the_ids_of_two_recorded_drones_that_collide():
    """The recorded S8 crash of ``test_tracking_byte`` with size memory and the still hypothesis off:
    the merged-box policy alone keeps the big drone's ID through the fall, as those two do."""
    from tests.perception.tracking.test_tracking_byte import _recorded_ids

    def ids(on, a, b):
        return {t for t in on[a:b] if t is not None}

    alone = _recorded_ids(TrackerConfig(size_memory=False, lost_hypotheses="coast"))
    before = ids(alone[2], 10, 36)
    assert len(before) == 1 and ids(alone[2], 48, 70) == before
    assert ids(alone[1], 10, 36) != before


def test_through_random_crowds_members_stay_consistent_and_ids_unique():
    """Many targets on crossing paths, boxes merged and dropped at random, a camera that jumps now and
    then: every member is a lost track whose holder is alive and not itself a member, is released
    within max_s, and the reported IDs are unique per frame."""
    rng = np.random.default_rng(7)
    cfg = TrackerConfig(refind={"merged": {"max_s": 0.5}})
    tracker = ByteTracker(cfg)
    n, members_seen = 8, 0
    pos = rng.uniform(60, 300, size=(n, 2))
    vel = rng.normal(0, 4, size=(n, 2))
    for f in range(400):
        pos += vel
        vel[(pos < 20) | (pos > 340)] *= -1
        boxes = [np.array([x - 10, y - 3, x + 10, y + 3]) for x, y in pos]
        dets = []
        for i, b in enumerate(boxes):
            near = [j for j in range(i) if np.abs(pos[i] - pos[j]).max() < 15]
            if near:  # seen as one box with a neighbour
                j = near[0]
                dets[j] = Detection(
                    np.minimum(b, boxes[j]).tolist()[:2] + np.maximum(b, boxes[j]).tolist()[2:], 0.7
                )
                dets.append(Detection(b, 0.0))
            elif rng.random() < 0.1:
                dets.append(Detection(b, 0.0))  # missed
            else:
                dets.append(Detection(b, float(rng.uniform(0.3, 0.95))))
        dets = [Detection(np.asarray(d.box, dtype=float), d.score) for d in dets if d.score > 0]
        H = None
        if f % 97 == 50:  # a gimbal step: the view jumps by a third of the frame
            H = Homography(np.array([[1.0, 0, 120.0], [0, 1.0, 0], [0, 0, 1.0]]), "imu", 1.0)
        out = tracker.update(dets, H, f / FPS, SIZE)
        ids = [t.track_id for t in out]
        assert len(ids) == len(set(ids))
        alive = {id(r) for r in tracker._tracks}
        for r in tracker._tracks:
            if r.merge is not None:
                members_seen += 1
                assert r.state.name == "LOST"
                assert id(r.merge.holder) in alive and r.merge.holder.merge is None
                assert f / FPS - r.merge.since <= 0.5 + 1e-6
    assert members_seen > 20  # the scene did exercise the policy


def test_on_the_bare_core_it_alone_keeps_the_pair_apart():
    """Every other policy off (the core of ``test_tracking_policies``), the merged-box policy on: the
    meeting of two drones still ends with each ID on its own drone, and without it they swap."""
    core = {
        "memory": {"size": False, "still_hypothesis": False},
        "reentry": {"max_s": 0.0, "wait_s": 0.0},
        "motion": {"camera_hypothesis": False},
    }
    alone = TrackerConfig(**core, refind={"max_s": 0.0})
    before, after, _ = _meeting(ByteTracker(alone), part_down=6.0)
    assert after == before
    bare = TrackerConfig(**core, refind={"max_s": 0.0, "merged": {"enabled": False}})
    before, after, _ = _meeting(ByteTracker(bare), part_down=6.0)
    assert after != before
