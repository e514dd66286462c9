"""The core with every policy off, the camera-motion interface, and each policy on its own."""

import numpy as np
import pytest

from perception.tracking import ByteTracker, TrackerConfig
from perception.tracking.association import Predictions
from perception.tracking.config import MemoryConfig, MotionConfig, ReentryConfig, RefindConfig
from perception.tracking.kalman import BoxKalman
from perception.tracking.motion import HomographyTransformation, from_homography
from perception.tracking.policies.heirs import HeirMatcher
from perception.tracking.policies.memory import MemoryPolicy
from perception.tracking.policies.reentry import ReentryPolicy
from perception.tracking.policies.refind import RefindPolicy
from perception.tracking.state import TrackRecord, means_to_xyxy
from perception.types import Detection, Homography, TrackState

SIZE = (360, 360)
CORE_ONLY = TrackerConfig(
    memory={"size": False, "still_hypothesis": False},
    refind={"max_s": 0.0, "merged": {"enabled": False}},
    reentry={"max_s": 0.0, "wait_s": 0.0},
    motion={"camera_hypothesis": False},
)


def _det(cx: float, cy: float, size: float = 8.0, score: float = 0.9) -> Detection:
    h = size / 2
    return Detection(np.array([cx - h, cy - h, cx + h, cy + h]), score)


def _shift(dx: float, dy: float = 0.0) -> Homography:
    return Homography(np.array([[1.0, 0, dx], [0, 1.0, dy], [0, 0, 1.0]]), "imu")


# -- the core alone ---------------------------------------------------------------------------------


def test_the_core_alone_keeps_an_id_through_a_short_gap_and_low_scores():
    tracker = ByteTracker(CORE_ONLY)
    ids = []
    for k in range(30):
        if 10 <= k < 15:  # missed for 5 frames, well within max_lost_s
            dets = []
        elif 20 <= k < 25:  # seen only at a low score: keeps the track, starts none
            dets = [_det(100 + 2 * k, 100, score=0.3)]
        else:
            dets = [_det(100 + 2 * k, 100)]
        ids += [t.track_id for t in tracker.update(dets, None, k / 30, SIZE)]
    assert set(ids) == {1}
    assert len(ids) == 30 - 1 - 5  # from its second hit on, every frame it was seen
    # A low-score detection alone never starts a track.
    tracker = ByteTracker(CORE_ONLY)
    for k in range(5):
        assert tracker.update([_det(50, 50, score=0.3)], None, k / 30, SIZE) == []
    assert tracker.num_tracks == 0


def test_the_core_alone_follows_a_pan_only_through_the_injected_motion():
    def run(give_motion: bool) -> set[int]:
        tracker, ids, x = ByteTracker(CORE_ONLY), set(), 180.0
        for k in range(40):
            dx = 12.0 if k % 20 < 10 else -12.0  # the camera pans; the target holds still in the world
            x += dx
            out = tracker.update(
                [_det(x, 150)] if k % 5 else [], _shift(dx) if give_motion else None, k / 30, SIZE
            )
            ids |= {t.track_id for t in out}
        return ids

    assert run(True) == {1}
    assert len(run(False)) > 1


# -- motion -----------------------------------------------------------------------------------------


def test_a_homography_that_moves_nothing_is_no_motion():
    assert from_homography(None) is None
    assert from_homography(Homography.identity()) is None
    assert from_homography(Homography(np.full((3, 3), np.nan))) is None
    small = _shift(0.5, 0.5)
    assert isinstance(from_homography(small, SIZE), HomographyTransformation)
    assert from_homography(small, SIZE, identity_px=1.0) is None
    assert from_homography(_shift(3.0), SIZE, identity_px=1.0) is not None


def test_the_transformation_moves_points_means_and_covariances_as_the_kalman_warp():
    a = np.radians(2.0)
    m = np.array([[np.cos(a), -np.sin(a), 4.0], [np.sin(a), np.cos(a), -2.0], [1e-5, 0, 1.0]])
    motion = HomographyTransformation(m)
    kf = BoxKalman()
    means, covs = kf.initiate(np.array([[100.0, 120.0, 10.0, 8.0], [300.0, 40.0, 6.0, 6.0]]))
    got = motion.warp_states(means, covs)
    want = BoxKalman.warp(means, covs, m)
    np.testing.assert_allclose(got[0], want[0])
    np.testing.assert_allclose(got[1], want[1])
    p = np.array([[100.0, 120.0]])
    uvw = m @ np.array([100.0, 120.0, 1.0])
    np.testing.assert_allclose(motion.warp_points(p), [uvw[:2] / uvw[2]])
    np.testing.assert_allclose(motion.warp_rays(np.array([[100.0, 120.0, 1.0]])), [uvw])
    huge = np.tile(np.eye(8) * 1e12, (1, 1, 1))
    _, capped = motion.warp_states(means[:1], huge)
    assert np.abs(capped).max() <= 1e8 * 1.0000001


# -- memory -----------------------------------------------------------------------------------------


def test_memory_alone_seeks_a_lost_track_where_it_was_last_seen_carried_by_the_camera():
    policy = MemoryPolicy(MemoryConfig())
    t = TrackRecord(1, TrackState.LOST, 0.9)
    for w in (10.0, 12.0, 30.0):  # one merged box does not move the median
        t.memory.add_size(w, 10.0)
    t.motion.last_seen = (100.0, 50.0)
    preds = Predictions(world=np.array([[0.0, 0.0, 1.0, 1.0]]))
    means = np.array([[0.0, 0.0, 40.0, 40.0, 0, 0, 0, 0]])
    policy.prepare(preds, [t], means, HomographyTransformation(_shift(5.0, -2.0).matrix))
    np.testing.assert_allclose(preds.memory_wh, [[12.0, 10.0]])
    np.testing.assert_allclose(preds.still[0], means_to_xyxy(np.array([[105.0, 48.0, 12.0, 10.0]]))[0])
    off = Predictions(world=preds.world)
    MemoryPolicy(MemoryConfig(size=False, still_hypothesis=False)).prepare(off, [t], means, None)
    assert off.memory_wh is None and off.still == {}


def test_memory_takes_no_look_from_a_box_the_border_cuts():
    policy = MemoryPolicy(MemoryConfig())
    dets = [_det(100, 100), Detection(np.array([0.0, 10.0, 6.0, 18.0]), 0.9)]
    for d in dets:
        d.embedding = np.ones(3)
    boxes = np.array([d.box for d in dets])
    looks = policy.looks(dets, boxes, SIZE)
    assert looks[0] is not None and looks[1] is None


# -- re-find ----------------------------------------------------------------------------------------


def test_refind_alone_waits_where_the_track_was_last_seen_at_its_typical_size():
    policy = RefindPolicy(RefindConfig(max_s=4.0), max_lost_s=1.0)
    t = TrackRecord(1, TrackState.LOST, 0.9, last_update_time=0.0)
    for _ in range(5):
        t.memory.add_size(12.0, 12.0)
    t.last_det = np.array([98.0, 98.0, 102.0, 102.0])  # a fading sliver
    t.exit.in_view = True
    policy.on_lost(t)
    assert t.exit.point == (100.0, 100.0, 12.0, 12.0)
    assert not policy.waiting(t, 0.5) and policy.waiting(t, 1.5)
    t.motion.img_track.extend([(0.0, 90.0, 100.0), (0.5, 100.0, 100.0)])
    assert policy.camera_coast(t, 1.5) == pytest.approx((120.0, 100.0))
    t2 = TrackRecord(2, TrackState.LOST, 0.9)
    t2.last_det = t.last_det
    RefindPolicy(RefindConfig(max_s=0.0), 1.0).on_lost(t2)
    assert t2.exit.point is None  # off


# -- re-entry and heirs -----------------------------------------------------------------------------


def _leaving(world_still: bool) -> TrackRecord:
    t = TrackRecord(1, TrackState.LOST, 0.9)
    for k in range(10):  # image steps of 8 px a frame to the right; the camera's share is 8 or 0
        t.motion.steps.append((k / 30, 8.0, 0.0, 0.0 if world_still else 8.0, 0.0))
    return t


def test_reentry_alone_a_track_that_held_still_waits_only_where_the_camera_carries_it():
    policy = ReentryPolicy(ReentryConfig(), MotionConfig())
    box = np.array([352.0, 146.0, 360.0, 154.0])
    at = policy.border_exit(box, SIZE)
    assert at is not None and policy.border_exit(np.array([100.0, 100, 108, 108]), SIZE) is None
    for still in (True, False):
        t = _leaving(still)
        means = np.zeros((1, 8))
        means[0, 4:] = 5.0
        policy.on_exit(t, 0, means, box, at, SIZE)
        assert np.all(means[0, 4:] == 0.0)  # held still in the world out of view
        assert np.isnan(t.exit.point[0]) == still and (t.exit.held_edge is not None) == still
    # Its ray follows the camera: 40 px of pan to the left bring it back into view.
    policy.carry([t], HomographyTransformation(_shift(-40.0).matrix))
    x, y, z = t.exit.ray
    assert x / z == pytest.approx(316.0) and y / z == pytest.approx(150.0)


def test_reentry_alone_refutes_a_parked_track_whose_carried_point_is_in_view_without_it():
    policy = ReentryPolicy(ReentryConfig(max_s=1.0, exit_refute_s=0.5), MotionConfig())
    t = TrackRecord(1, TrackState.LOST, 0.9)
    t.exit.point, t.exit.time = (float("nan"), float("nan"), 8.0, 8.0), 0.0
    t.exit.ray = np.array([200.0, 150.0, 1.0])
    assert policy.parked(t, 1.5)
    assert policy.refute([t], SIZE, 1.5) == set()  # first seen in view now
    assert policy.refute([t], SIZE, 1.8) == set()
    assert policy.refute([t], SIZE, 2.1) == {0}
    assert policy.is_jump(HomographyTransformation(_shift(300.0).matrix), SIZE)
    assert not policy.is_jump(HomographyTransformation(_shift(30.0).matrix), SIZE)


def test_heirs_pair_a_newborn_with_the_track_waiting_nearest_and_claim_it():
    reentry = ReentryPolicy(ReentryConfig(), MotionConfig())
    matcher = HeirMatcher(reentry, RefindPolicy(RefindConfig(), 1.0))
    tracks = []
    for k, y in enumerate((60.0, 250.0)):
        t = TrackRecord(k + 1, TrackState.LOST, 0.9)
        t.exit.point, t.exit.time = (358.0, y, 8.0, 8.0), 0.0
        tracks.append(t)
    preds = Predictions(world=np.array([[400.0, 56, 408, 64], [400.0, 246, 408, 254]]))
    boxes = np.array([[348.0, 242.0, 356.0, 250.0]])
    out = matcher.match(tracks, preds, boxes, [None], [0], SIZE, set(), 1.0)
    assert out == {0: tracks[1]} and tracks[1].claimed and not tracks[0].claimed
    # Too far from both: a fresh track.
    far = np.array([[100.0, 150.0, 108.0, 158.0]])
    assert matcher.match(tracks, preds, far, [None], [0], SIZE, set(), 1.0) == {}


# -- config -------------------------------------------------------------------------------------------


def test_old_flat_keys_land_in_their_sections_and_dropped_choices_are_named():
    from pydantic import ValidationError

    cfg = TrackerConfig(refind_max_dist=0.1, reentry_max_s=2.0, output_lost=True, motion_hypotheses="warped")
    assert cfg.refind.max_dist == 0.1 and cfg.reentry.max_s == 2.0 and cfg.output.lost
    assert not cfg.motion.camera_hypothesis
    assert TrackerConfig(cost="iou+distance", assignment="cost_limited") == TrackerConfig()
    with pytest.raises(ValidationError, match="lost_tracks"):
        TrackerConfig(lost_tracks="after_confirmed")
    with pytest.raises(ValidationError, match="reentry_match"):
        TrackerConfig(reentry_match="each_hit")
    with pytest.raises(ValidationError, match="no_such"):
        TrackerConfig(reentry={"no_such": 1})
    assert len(TrackerConfig.model_fields) <= 15
    assert all(f.description for f in TrackerConfig.model_fields.values())
