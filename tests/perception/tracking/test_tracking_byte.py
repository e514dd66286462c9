import numpy as np
import pytest

from app.config_loading import validate
from app.errors import ConfigError
from perception.egomotion import EgoMotionConfig, EgoMotionEstimator
from perception.tracking import ByteTracker, TrackerConfig
from perception.tracking.synthetic import count_id_switches, pan_scenario
from perception.types import Detection, Frame, Homography, TrackState


def _det(cx, cy, size=8.0, score=0.9):
    return Detection(np.array([cx - size / 2, cy - size / 2, cx + size / 2, cy + size / 2]), score)


def _run_pan(use_h: bool):
    intr, frames = pan_scenario(fps=15.0, duration_s=4.0, yaw_rate_deg_s=20.0)
    est = EgoMotionEstimator(EgoMotionConfig(mode="imu"))
    tracker = ByteTracker()
    blank = np.zeros((intr.height, intr.width, 3), np.uint8)
    outs = []
    for k, f in enumerate(frames):
        h = est.update(Frame(blank, f.timestamp, k, "rgb", intr), f.attitude)
        if k > 0:
            assert h.source == "imu"
            np.testing.assert_allclose(h.matrix, f.homography.matrix, atol=1e-9)
        outs.append(tracker.update(f.detections, h if use_h else None, f.timestamp))
    return frames, outs


def test_id_survives_a_20_deg_per_s_pan_only_with_the_homography():
    frames, outs = _run_pan(use_h=True)
    stats = count_id_switches(frames, outs)
    ids = {t.track_id for o in outs for t in o}
    assert ids == {1}
    assert stats.id_switches == 0
    # Tracked in every frame after confirmation.
    assert stats.matched >= len(frames) - (TrackerConfig().min_hits - 1)

    frames, outs = _run_pan(use_h=False)
    stats_no_h = count_id_switches(frames, outs)
    ids_no_h = {t.track_id for o in outs for t in o}
    # Without compensation the pan reversals (27 px/frame velocity jumps) break the track.
    assert len(ids_no_h) > 1 or stats_no_h.matched < 0.5 * len(frames)


def test_ten_frame_occlusion_keeps_the_id():
    tracker = ByteTracker()
    ident = Homography.identity()
    seen = []
    for k in range(40):
        t = k / 15
        dets = [] if 15 <= k < 25 else [_det(50 + 45 * t, 100 + 15 * t)]
        out = tracker.update(dets, ident, t)
        if 15 <= k < 25:
            assert out == []  # lost tracks are not output by default
            assert tracker.num_tracks == 1
        seen += [o.track_id for o in out]
    assert set(seen) == {1}
    tentative = TrackerConfig().min_hits - 1  # frames before confirmation are not output
    assert len(seen) == 40 - 10 - tentative  # ten occluded


def test_tentative_tracks_need_min_hits_and_are_output_on_request():
    cfg = TrackerConfig(min_hits=3, output_tentative=True)
    tracker = ByteTracker(cfg)
    states = [tracker.update([_det(100.0, 100.0)], None, k / 30)[0].state for k in range(4)]
    assert states == [TrackState.TENTATIVE, TrackState.TENTATIVE, TrackState.CONFIRMED, TrackState.CONFIRMED]
    # Default: tentative ones are hidden.
    tracker = ByteTracker(TrackerConfig(min_hits=3))
    assert [len(tracker.update([_det(100.0, 100.0)], None, k / 30)) for k in range(4)] == [0, 0, 1, 1]


def test_low_score_detections_keep_tracks_but_never_start_them():
    tracker = ByteTracker(TrackerConfig(min_hits=1))
    assert tracker.update([_det(200.0, 200.0, score=0.3)], None, 0.0) == []
    assert tracker.num_tracks == 0
    out = tracker.update([_det(100.0, 100.0)], None, 0.1)
    assert [o.track_id for o in out] == [1]  # the low det consumed no id
    tid = out[0].track_id
    for k in range(2, 6):
        out = tracker.update([_det(100.0 + k, 100.0, score=0.3)], None, k / 10)
        assert [o.track_id for o in out] == [tid]
        assert out[0].score == pytest.approx(0.3)


def test_lost_tracks_are_removed_after_the_lost_buffer():
    tracker = ByteTracker(TrackerConfig(min_hits=1, max_lost_s=5 / 30, output_lost=True))
    tracker.update([_det(100.0, 100.0)], None, 0.0)
    states = [tracker.update([], None, k / 30) for k in range(1, 8)]
    assert [len(s) for s in states] == [1, 1, 1, 1, 1, 0, 0]
    assert states[0][0].state == TrackState.LOST and states[0][0].time_since_update == 1
    assert tracker.num_tracks == 0


def test_the_lost_buffer_is_the_same_time_at_any_frame_rate():
    # 1 s is 30 frames at 30 fps and 10 at 10 fps (ByteTrack scales its frame buffer the same way).
    for fps, kept in ((30.0, 30), (10.0, 10)):
        tracker = ByteTracker(TrackerConfig(min_hits=1, max_lost_s=1.0, output_lost=True))
        tracker.update([_det(100.0, 100.0)], None, 0.0)
        alive = [len(tracker.update([], None, k / fps)) for k in range(1, 41)]
        assert alive == [1] * kept + [0] * (40 - kept)


def test_velocity_is_in_pixels_per_second_and_labels_carry_over():
    tracker = ByteTracker(TrackerConfig(min_hits=1))
    out = []
    for k in range(30):
        out = tracker.update([_det(50.0 + 60.0 * k / 15, 80.0 - 30.0 * k / 15)], None, k / 15)
        if k == 10:
            out[0].label, out[0].label_confidence = "drone", 0.8
    vx, vy = out[0].velocity
    assert vx == pytest.approx(60.0, abs=3.0) and vy == pytest.approx(-30.0, abs=3.0)
    assert out[0].label == "drone" and out[0].label_confidence == 0.8
    assert out[0].age == 29 and out[0].hits == 30


def test_homography_moves_predictions_of_all_tracks():
    tracker = ByteTracker(TrackerConfig(min_hits=1))
    dets = [_det(60.0 + 40 * i, 100.0, size=6.0) for i in range(5)]
    tracker.update(dets, None, 0.0)
    shift = np.array([[1.0, 0.0, 30.0], [0.0, 1.0, -20.0], [0.0, 0.0, 1.0]])
    moved = [_det(60.0 + 40 * i + 30.0, 80.0, size=6.0) for i in range(5)]
    out = tracker.update(moved, Homography(shift, "imu"), 1 / 30)
    assert sorted(o.track_id for o in out) == [1, 2, 3, 4, 5]
    for o in out:
        assert o.center[0] == pytest.approx(60.0 + 40 * (o.track_id - 1) + 30.0, abs=0.5)


def test_empty_and_invalid_detections_are_harmless():
    tracker = ByteTracker()
    assert tracker.update([], None, 0.0) == []
    bad = [Detection(np.array([np.nan, 0, 1, 1]), 0.9), Detection(np.array([5.0, 5.0, 5.0, 9.0]), 0.9)]
    assert tracker.update(bad, Homography.identity(), 0.1) == []
    assert tracker.num_tracks == 0


def test_config_errors_name_the_key():
    with pytest.raises(ConfigError, match="cost"):
        validate({"cost": "giou"}, TrackerConfig, "t.yaml")
    with pytest.raises(ConfigError, match="min_hits"):
        validate({"min_hits": 0}, TrackerConfig, "t.yaml")


def test_occlusion_during_a_pan_keeps_the_id_with_the_homography():
    intr, frames = pan_scenario(fps=15.0, duration_s=4.0, yaw_rate_deg_s=20.0)
    est = EgoMotionEstimator(EgoMotionConfig(mode="imu"))
    tracker = ByteTracker()
    blank = np.zeros((intr.height, intr.width, 3), np.uint8)
    ids = set()
    for k, f in enumerate(frames):
        h = est.update(Frame(blank, f.timestamp, k, "rgb", intr), f.attitude)
        dets = [] if 20 <= k < 30 else f.detections  # 10 frames hidden, across a pan reversal
        ids |= {t.track_id for t in tracker.update(dets, h, f.timestamp)}
    assert ids == {1}


def _follow_run(hyp: str, world_fixed: bool, follow: bool = False) -> tuple[set[int], int]:
    """The camera turns 40 px/frame back and forth; the target either stays centred (the camera
    follows it) or holds still in the world (it moves with the opposite of the turn)."""
    tracker = ByteTracker(TrackerConfig(motion_hypotheses=hyp, motion={"follow_hypothesis": follow}))
    ids, x, tracked = set(), 200.0, 0
    for k in range(40):
        shift = 40.0 if (k // 8) % 2 == 0 else -40.0  # direction reverses every 8 frames
        H = Homography(np.array([[1.0, 0, -shift], [0, 1, 0], [0, 0, 1]]), "imu", 1.0)  # noqa: N806
        if world_fixed:
            x -= shift if k else 0.0
        out = tracker.update([_det(x, 120.0)], H if k else None, k / 10.0)
        ids |= {t.track_id for t in out}
        tracked += bool(out)
    return ids, tracked


def test_camera_fixed_hypothesis_keeps_a_followed_target_and_world_fixed_still_works():
    # A target the gimbal keeps centred: the warped prediction jumps 40 px per frame away from it.
    ids, tracked = _follow_run("warped", world_fixed=False)
    assert tracked < 10  # never (or hardly ever) confirmed
    every_frame = 40 - (TrackerConfig().min_hits - 1)  # output from its confirmation on
    assert _follow_run("warped+raw", world_fixed=False) == ({1}, every_frame)
    # A target fixed in the world: the warp is right, and the extra hypothesis does not break it.
    assert _follow_run("warped", world_fixed=True) == ({1}, every_frame)
    assert _follow_run("warped+raw", world_fixed=True) == ({1}, every_frame)


def test_follow_hypothesis_keeps_a_followed_target_through_turns_and_world_fixed_still_works():
    # The turn reverses every 8 frames: the warped prediction is off by the change (80 px) then, and
    # by the whole turn while the newborn track's velocity is still its prior.
    every_frame = 40 - (TrackerConfig().min_hits - 1)
    assert _follow_run("warped", world_fixed=False, follow=True) == ({1}, every_frame)
    assert _follow_run("warped", world_fixed=True, follow=True) == ({1}, every_frame)


SIZE = (360, 360)


def _exit_and_return(tracker, image_size, gap, back_y=200.0, spurious=None):
    """A target crosses to the right edge at 8 px/frame (leaving at y 130), is out of view for ``gap``
    frames, comes back at the same edge 70 px lower (the camera catches up with it; too far for the
    ordinary association) and moves left. Returns the IDs output before / after and the labels after."""
    before, after, k = [], [], 0
    for k in range(40):  # x 40 -> 352, then out
        out = tracker.update([_det(40.0 + 8 * k, 150.0 - 0.5 * k)], None, k / 30, image_size)
        for o in out:
            o.label, o.label_confidence, o.class_locked = "drone", 0.9, True
        before += [o.track_id for o in out]
    for j in range(gap):
        k += 1
        dets = [_det(*spurious)] if spurious is not None and j == gap // 2 else []
        tracker.update(dets, None, k / 30, image_size)
    labels = []
    for j in range(30):
        k += 1
        out = tracker.update([_det(354.0 - 4 * j, back_y + j)], None, k / 30, image_size)
        after += [o.track_id for o in out]
        labels += [(o.label, o.class_locked) for o in out]
    return before, after, labels


def test_a_target_that_leaves_the_view_and_comes_back_keeps_its_id_and_class():
    before, after, labels = _exit_and_return(ByteTracker(), SIZE, gap=90)
    assert set(before) == {1}
    # confirmed again after min_hits, same ID
    assert set(after) == {1} and len(after) == 30 - (TrackerConfig().min_hits - 1)
    assert set(labels) == {("drone", True)}  # the locked class survives the absence
    # Without the frame size (or with re-entry off) the lost track has long expired: a new ID.
    _, after_off, _ = _exit_and_return(ByteTracker(), None, gap=90)
    assert set(after_off) == {2}
    _, after_off, _ = _exit_and_return(ByteTracker(TrackerConfig(reentry_max_s=0)), SIZE, gap=90)
    assert set(after_off) == {2}


def _comes_back_in_part(cfg: TrackerConfig, corner_first: bool = False) -> tuple[set[int], set[int]]:
    """A 30x12 target leaves over the right edge, is away for 1 s and comes back over it 60 px lower
    (too far for the ordinary association) at 1 px a frame, so the border cuts its first boxes to
    slivers 1, 2, 3 px wide, as the simulator's visible-extent truth and a detector that sees the part
    in view both do. ``corner_first``: the first box of the return is a 1x1 px corner of the target.
    Returns the IDs output before and after."""
    tracker, before, after = ByteTracker(cfg), set(), set()

    def clipped(cx: float, cy: float) -> Detection:
        box = np.array([cx - 15.0, cy - 6.0, min(cx + 15.0, 360.0), cy + 6.0])
        return Detection(box, 0.9)

    k = 0
    for k in range(40):  # centre 200 -> 356 at 4 px a frame: the last boxes are cut by the edge
        before |= {o.track_id for o in tracker.update([clipped(200.0 + 4 * k, 150.0)], None, k / 30, SIZE)}
    for _ in range(30):
        k += 1
        tracker.update([], None, k / 30, SIZE)
    for j in range(30):
        k += 1
        det = clipped(374.0 - j, 210.0)
        if corner_first and j == 0:
            det = Detection(np.array([359.0, 209.5, 360.0, 210.5]), 0.9)
        after |= {o.track_id for o in tracker.update([det], None, k / 30, SIZE)}
    return before, after


def test_reentry_is_gated_by_time_distance_and_confirmation():
    # Past reentry_max_s (6 s at 30 fps) the exited track is out of the ordinary association but
    # waits for an heir up to reentry_wait_s (30 s); past that, or far from where it left, a new ID.
    _, after, _ = _exit_and_return(ByteTracker(), SIZE, gap=200)
    assert set(after) == {1}
    _, after, _ = _exit_and_return(ByteTracker(TrackerConfig(reentry_wait_s=0)), SIZE, gap=200)
    assert set(after) == {2}
    _, after, _ = _exit_and_return(ByteTracker(), SIZE, gap=31 * 30)
    assert set(after) == {2}
    _, after, _ = _exit_and_return(ByteTracker(), SIZE, gap=90, back_y=320.0)
    assert 1 not in set(after)
    # A one-frame false detection near the exit dies tentative and does not use up the old ID.
    _, after, _ = _exit_and_return(ByteTracker(), SIZE, gap=90, spurious=(350.0, 175.0))
    assert set(after) == {1}


def _returns_smeared(cfg: TrackerConfig) -> set[int]:
    """As ``_exit_and_return`` (90 frames away), but the first box of the return is smeared to 80x32
    px, as a gimbal still slewing (diagonally) to the angle the telemetry reports blurs it: 10x the
    target, past the re-entry size gate, and 4x along the height the right edge does not cut.
    Returns the IDs output after the return."""
    tracker, k, after = ByteTracker(cfg), 0, set()
    for k in range(40):
        tracker.update([_det(40.0 + 8 * k, 150.0 - 0.5 * k)], None, k / 30, SIZE)
    for _ in range(90):
        k += 1
        tracker.update([], None, k / 30, SIZE)
    for j in range(30):
        k += 1
        d = _det(354.0 - 4 * j, 200.0 + j)
        if j == 0:
            d.box = d.box + np.array([-36.0, -12.0, 36.0, 12.0])
        after |= {o.track_id for o in tracker.update([d], None, k / 30, SIZE)}
    return after


def test_a_newcomer_whose_first_box_is_smeared_takes_a_fresh_id_outside_a_jump_of_the_view():
    # Matched against the waiting tracks at its first box only (no jump of the view, so no retry),
    # the newcomer fails the size gate and takes a fresh ID rather than a guessed one.
    assert _returns_smeared(TrackerConfig()) == {2}


def _swept_away_and_back(tracker):
    x, y, ids, out_frames = 300.0, 100.0, [], 0
    moves = [(4.0, 0.0)] * 30 + [(4.0, 6.0)] * 25 + [(-4.0, 0.0)] * 60
    for k, (dx, dy) in enumerate(moves):
        x, y = x + dx, y + dy
        H = Homography(np.array([[1.0, 0, dx], [0, 1.0, dy], [0, 0, 1.0]]), "imu")  # noqa: N806
        dets = [_det(x, y)] if x < 356 else []
        out_frames += not dets
        ids += [o.track_id for o in tracker.update(dets, H, k / 30, SIZE)]
    return ids, out_frames, y


def test_a_target_the_camera_swept_away_from_comes_back_where_the_homography_says():
    # A world-fixed target; the camera turns so it leaves over the right edge, tilts, and turns back.
    # It re-enters 140 px below where it left (beyond the exit-point gate), where the warp has carried
    # the held exit point: the exited track is re-found by the ordinary association, because it was
    # kept beyond max_lost_s.
    ids, out_frames, y = _swept_away_and_back(ByteTracker())
    assert set(ids) == {1}
    assert y > 240 and out_frames > 30
    ids, _, _ = _swept_away_and_back(ByteTracker(TrackerConfig(reentry_max_s=0)))
    assert set(ids) == {1, 2}


def test_a_followed_target_missed_for_two_seconds_is_refound_where_its_image_motion_carries_it():
    # The camera pans after a target that drifts right through the image at 2 px/frame. While the
    # detector misses it (60 frames, past max_lost_s) both turn the other way together: the pan
    # reverses (the world now moves right by 5 px/frame in the image) and the target with it, so it
    # keeps its image motion. Where the world-fixed cues put it, it is not.
    tracker, ids, x = ByteTracker(), [], 60.0
    for k in range(40):
        x += 2.0
        H = Homography(np.array([[1.0, 0, -5.0], [0, 1.0, 0], [0, 0, 1.0]]), "imu")  # noqa: N806
        ids.append({o.track_id for o in tracker.update([_det(x, 180.0, size=10.0)], H, k / 30, SIZE)})
    last_seen, world_velocity = x, 2.0 + 5.0
    for k in range(40, 100):
        x += 2.0
        H = Homography(np.array([[1.0, 0, 5.0], [0, 1.0, 0], [0, 0, 1.0]]), "imu")  # noqa: N806
        ids.append({o.track_id for o in tracker.update([], H, k / 30, SIZE)})
    held, coasted = last_seen + 5.0 * 60, last_seen + (world_velocity + 5.0) * 60
    assert min(abs(held - x), abs(coasted - x)) > 0.3 * np.hypot(*SIZE)  # beyond every other gate
    for k in range(100, 130):
        x += 2.0
        ids.append({o.track_id for o in tracker.update([_det(x, 180.0, size=10.0)], H, k / 30, SIZE)})
    assert set().union(*ids) == {1}
    assert ids[-1] == {1} and not ids[60]


def _yaw_turn(tracker, turn_deg, frames, newcomer_at=None):
    """A world-fixed target ahead; the camera (360 px, f 583 px) yaws right by ``turn_deg`` over
    ``frames`` frames at 30 fps, the homography being the exact K R K^-1 of each step. The target is
    detected wherever it projects into the view; ``newcomer_at`` (frame, x) adds a second target that
    appears in the image centre from that frame on. Returns {frame: IDs output}."""
    f, c = 583.0, 180.0
    K = np.array([[f, 0, c], [0, f, c], [0, 0, 1.0]])  # noqa: N806
    step = np.radians(turn_deg / frames)
    R = np.array([[np.cos(step), 0, -np.sin(step)], [0, 1, 0], [np.sin(step), 0, np.cos(step)]])  # noqa: N806
    H = Homography(K @ R @ np.linalg.inv(K), "imu")  # noqa: N806
    ids = {}
    for k in range(frames + 1 + 40):
        yaw = np.radians(turn_deg) * min(k, frames) / frames
        theta = (-yaw + np.pi) % (2 * np.pi) - np.pi  # the target's bearing from the optical axis
        dets = []
        if abs(theta) < np.radians(80):
            x = c + f * np.tan(theta)
            if 4 < x < 356:
                dets.append(_det(x, 150.0))
        if newcomer_at is not None and k >= newcomer_at:
            dets.append(_det(c, 250.0))
        ids[k] = {o.track_id for o in tracker.update(dets, H if 0 < k <= frames else None, k / 30, SIZE)}
    return ids


def test_a_target_comes_back_with_its_id_after_the_camera_turns_full_circle():
    # Out at the left edge after ~17 deg, back from the right edge after ~343 deg (11 s later): where
    # the homographies, multiplied through, carry the point it left at; nowhere near the exit point.
    ids = _yaw_turn(ByteTracker(), 360.0, 360)
    seen = [k for k, v in ids.items() if v]
    assert ids[seen[0]] == {1} and ids[seen[-1]] == {1}
    assert set().union(*ids.values()) == {1}
    assert any(not ids[k] for k in range(seen[0], seen[-1]))  # it really was out of view
    ids = _yaw_turn(ByteTracker(TrackerConfig(reentry_wait_s=0)), 360.0, 360)
    assert set().union(*ids.values()) == {1, 2}


def _sweep_there_and_back(tracker):
    """The camera (360 px, f 583 px) yaws right at 20 deg/s to 60 deg and back, the homography being
    the exact K R K^-1 of each step. Target A (bearing 0) leaves over the left edge at 17 deg; target B
    (bearing 35 deg) crosses the view from the right, unseen by the detector until it is 40 px from the
    left edge, 1.6 s after A left (a far drone found late, as in T1); on the way back both are seen
    wherever they are in view. Returns, per target, the set of IDs it was output with."""
    f, c = 583.0, 180.0
    K = np.array([[f, 0, c], [0, f, c], [0, 0, 1.0]])  # noqa: N806
    step = np.radians(60.0 / 90)
    yaws = [step * k for k in range(91)] + [step * (90 - k) for k in range(1, 91)] + [0.0] * 30
    ids: dict[str, set[int]] = {"A": set(), "B": set()}
    for k, yaw in enumerate(yaws):
        d = yaw - yaws[k - 1] if k else 0.0
        R = np.array([[np.cos(d), 0, -np.sin(d)], [0, 1, 0], [np.sin(d), 0, np.cos(d)]])  # noqa: N806
        dets = {}
        for name, bearing, y in (("A", 0.0, 150.0), ("B", np.radians(35.0), 175.0)):
            x = c + f * np.tan(bearing - yaw)
            if 4 < x < 356 and (name == "A" or k > 90 or x < 40):
                dets[name] = _det(x, y)
        out = tracker.update(list(dets.values()), Homography(K @ R @ np.linalg.inv(K), "imu"), k / 30, SIZE)
        for o in out:
            name = min(dets, key=lambda n: np.abs(dets[n].box - o.box).sum())
            ids[name].add(o.track_id)
    return ids


def test_a_world_fixed_target_that_left_waits_only_where_the_homography_carries_it():
    # A's image motion was all the camera's, so it comes back only where the homographies put it: B,
    # first seen near the edge where A left, is not A. Keeping the camera-fixed exit point too
    # (exit_world_frac 0, what an uncompensated tracker must do) hands B A's ID, and A comes back as
    # a third.
    ids = _sweep_there_and_back(ByteTracker())
    assert ids == {"A": {1}, "B": {2}}
    ids = _sweep_there_and_back(ByteTracker(TrackerConfig(exit_world_frac=0)))
    assert 1 in ids["B"] and ids["A"] != {1}


def _leaves_while_the_camera_pans(
    world_dx: float, back_at: int = 75, cfg: TrackerConfig | None = None
) -> set[int]:
    """The camera pans right (the world moves 6 px/frame left in the image) past a target that moves
    ``world_dx`` px/frame against the world; it leaves over the left edge (frame ~30), and from frame
    ``back_at`` a target is seen again at the edge where it left. Returns the IDs output from then on."""
    tracker, x, after = ByteTracker(cfg), 200.0, set()
    H = Homography(np.array([[1.0, 0, -6.0], [0, 1.0, 0], [0, 0, 1.0]]), "imu")  # noqa: N806
    for k in range(back_at + 75):
        x -= 6.0 - world_dx
        dets = [_det(x, 150.0)] if x > 4 else []
        if k >= back_at:
            dets = [_det(10.0 + 2 * (k - back_at), 165.0)]
        out = tracker.update(dets, H, k / 30, SIZE)
        if k >= back_at:
            after |= {o.track_id for o in out}
    return after


def test_only_a_target_that_held_still_in_the_world_leaves_its_exit_edge_to_others():
    # Hovering, it went where the pan carried it; flying at 2 px/frame (60 px/s, 360 px over the
    # 6-s re-entry window: beyond its gate) it could be anywhere, the edge where it left included.
    assert _leaves_while_the_camera_pans(0.0) == {2}
    assert _leaves_while_the_camera_pans(-2.0) == {1}


def test_the_edge_where_a_track_left_stops_being_a_cue_after_exit_camera_max_s():
    # A camera that follows its target catches up within seconds; 10 s on, a target at that edge is a
    # newcomer (the carried exit point is 1800 px away). Kept for as long as the track waits
    # (exit_camera_max_s 0, and not dropped for the camera's turn away either), the edge hands it
    # the old ID.
    assert _leaves_while_the_camera_pans(-2.0, back_at=330) == {2}
    keep = TrackerConfig(reentry={"exit_camera_max_s": 0, "exit_camera_max_turn": 0})
    assert _leaves_while_the_camera_pans(-2.0, back_at=330, cfg=keep) == {1}


def _still_target_pans_away_and_back(
    back: range,
    newcomer_from: int,
    newcomer,
    frames: int,
    cfg: TrackerConfig | None = None,
    jump: bool = False,
    back_px: float = 6.0,
) -> set[int]:
    """A target held still in the world leaves over the left edge as the camera pans right 6 px a
    frame (frames 0-29, gone from frame 16); the camera pans back ``back_px`` a frame over ``back``. From
    frame ``newcomer_from`` a target is seen at ``newcomer(k)`` (its centre). With ``jump`` a servo
    steps the view 400 px away and back at frames 35-36. Returns the IDs output from
    ``newcomer_from`` on."""
    tracker, x, after = ByteTracker(cfg), 100.0, set()
    for k in range(frames):
        dx = -6.0 if k < 30 else back_px if k in back else 0.0
        if jump and k in (35, 36):
            dx = 400.0 if k == 35 else -400.0
        H = Homography(np.array([[1.0, 0, dx], [0, 1.0, 0], [0, 0, 1.0]]), "imu")  # noqa: N806
        x += dx
        dets = [_det(x, 150.0)] if k < 30 and x > 4 else []
        if k >= newcomer_from:
            dets = [_det(*newcomer(k))]
        out = tracker.update(dets, H, k / 30, SIZE)
        if k >= newcomer_from:
            after |= {o.track_id for o in out}
    return after


def _back_where_it_is_not(cfg: TrackerConfig | None = None) -> set[int]:
    """The still target leaves; the camera holds 4 s, then pans back so that the point it left at is
    300 px inside the view, but it has gone. 3 s later another target appears at that point. Returns
    the IDs output for the newcomer."""
    return _still_target_pans_away_and_back(range(150, 200), 290, lambda k: (298.0, 152.0), 300, cfg)


def test_a_waiting_track_not_found_where_the_homography_carried_it_is_dropped():
    # Its carried exit point had been in view for 3 s with nobody there: the newcomer there is not it.
    assert _back_where_it_is_not() == {2}
    assert _back_where_it_is_not(TrackerConfig(exit_refute_s=0)) == {1}


def _flew_off_and_came_back(cfg: TrackerConfig | None = None, jump: bool = False) -> set[int]:
    """The still target leaves; the camera pans back so that the point it left at lies 250 px inside
    the view, but it is not there: it flew on. 4.1 s after it left it comes back over the edge where it
    left. Returns the IDs output from then on."""
    return _still_target_pans_away_and_back(
        range(40, 95), 140, lambda k: (6.0 + 2 * (k - 140), 155.0), 170, cfg, jump
    )


def test_a_still_target_not_found_where_the_homography_carried_it_may_return_by_its_exit_edge():
    # Its carried point was in view for 2 s with nobody there, so it did not hold still: within its
    # re-entry window the edge it left by is its cue again. Without that it comes back as a newcomer.
    assert _flew_off_and_came_back() == {1}
    assert _flew_off_and_came_back(TrackerConfig(exit_edge_on_refute=False)) == {2}
    # A jump of the view in between makes that edge a place in another image: a newcomer there is new.
    assert _flew_off_and_came_back(jump=True) == {2}


def _swept_past_and_came_back(cfg: TrackerConfig | None = None) -> set[int]:
    """The still target leaves; the camera pans back 15 px a frame, so that the point it left at
    crosses the whole view in 0.7 s and leaves it on the far side, with nobody there: it flew on.
    2.8 s after it left it comes back over the edge where it left. Returns the IDs output from then."""
    return _still_target_pans_away_and_back(
        range(40, 70), 100, lambda k: (6.0 + 2 * (k - 100), 155.0), 130, cfg, back_px=15.0
    )


def test_a_camera_sweeping_past_where_a_still_target_was_carried_refutes_it_within_a_second():
    # 0.7 s in view is 21 frames without it; the 2 s a waiting track's point needs (exit_refute_s)
    # would let the sweep pass, and the target, back by its exit edge, would come back as a newcomer.
    assert _swept_past_and_came_back() == {1}
    assert _swept_past_and_came_back(TrackerConfig(exit_edge_refute_s=2.0)) == {2}


def _back_over_the_edge_at_low_scores(cfg: TrackerConfig | None = None) -> set[int]:
    """A target leaves over the left edge of a still camera (frame 24) and comes back over it 7.2 s
    later (past reentry_max_s: only an heir takes its ID), first seen at 0.62 while the border cuts its
    box, then at scores alternating 0.45 / 0.55 (below new_track_thresh, and every other one below
    high_thresh). Returns the IDs output after it returns."""
    tracker, after = ByteTracker(cfg), set()
    for k in range(300):
        dets = [_det(100.0 - 4 * k, 150.0)] if 100.0 - 4 * k > 4 else []
        if k >= 240:
            j = k - 240
            dets = [_det(3.0 + 4 * j, 152.0, score=0.62 if j == 0 else 0.45 if j % 2 else 0.55)]
        out = tracker.update(dets, None, k / 30, SIZE)
        if k >= 240:
            after |= {o.track_id for o in out}
    return after


def _two_leave_one_returns(cfg: TrackerConfig) -> set[int]:
    """A white drone (contrast +0.25) and then a dark one (-0.45) leave over the right edge of a still
    camera, at y 130 and 200; the dark one comes back at y 150, nearer the white one's exit. Returns the
    IDs output for it after it returns."""
    tracker, after = ByteTracker(cfg), set()

    def det(x, y, look):
        d = _det(x, y)
        d.embedding = np.full(3, look)
        return d

    for k in range(120):
        dets = []
        if k < 40:
            dets.append(det(200.0 + 4 * k, 130.0, 0.25))
        if k < 60:
            dets.append(det(120.0 + 4 * k, 200.0, -0.45))
        if k >= 90:
            dets = [det(354.0 - 2 * (k - 90), 150.0, -0.42)]
        out = tracker.update(dets, None, k / 30, SIZE)
        if k >= 90:
            after |= {o.track_id for o in out}
    return after


def test_appearance_tells_apart_two_drones_that_left_by_the_same_edge():
    # By position the returning drone is 2.5x nearer the white one's exit than its own, and position
    # alone hands it the white one's ID. Its contrast matches the dark one's, which settles it.
    assert _two_leave_one_returns(TrackerConfig()) == {2}
    assert _two_leave_one_returns(TrackerConfig(reentry={"appearance_weight": 0})) == {1}


def test_a_target_appearing_where_an_exited_track_lies_behind_the_camera_gets_a_new_id():
    # After a 180 deg turn the point the first target left at is behind the camera; divided through,
    # its image coordinates would land in the image centre, where a second target appears.
    ids = _yaw_turn(ByteTracker(), 180.0, 180, newcomer_at=180)
    assert ids[200] == {2}
    assert set().union(*ids.values()) == {1, 2}


def test_an_exited_track_stays_finite_while_its_exit_point_turns_behind_the_camera():
    # 20 s of turning at 90 deg/s: the warp near 90 deg off the axis is near-singular; unchecked, the
    # exited track's covariance reached 1e75 in this run.
    import warnings

    f, c = 583.0, 180.0
    K = np.array([[f, 0, c], [0, f, c], [0, 0, 1.0]])  # noqa: N806
    step = np.radians(3.0)
    R = np.array([[np.cos(step), 0, -np.sin(step)], [0, 1, 0], [np.sin(step), 0, np.cos(step)]])  # noqa: N806
    H = Homography(K @ R @ np.linalg.inv(K), "imu")  # noqa: N806
    tracker = ByteTracker()
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        for k in range(600):
            theta = -k * step
            x = c + f * np.tan(theta) if abs(theta) < 1.2 else -1.0
            tracker.update([_det(x, 150.0)] if 8 < x < 352 else [], H if k else None, k / 30, SIZE)
    assert tracker.num_tracks == 1  # still waiting for an heir
    assert np.all(np.isfinite(tracker._covs)) and np.abs(tracker._covs).max() <= 1e8


def test_a_track_lost_inside_the_view_still_expires_after_the_lost_buffer():
    # With re-find off (with it on, the waiting case is tested below).
    tracker = ByteTracker(TrackerConfig(min_hits=1, max_lost_s=5 / 30, output_lost=True, refind_max_s=0.0))
    tracker.update([_det(100.0, 100.0)], None, 0.0, SIZE)
    states = [tracker.update([], None, k / 30, SIZE) for k in range(1, 8)]
    assert [len(s) for s in states] == [1, 1, 1, 1, 1, 0, 0]
    assert tracker.num_tracks == 0


def test_the_reported_box_is_the_matched_detection_and_a_lost_tracks_the_prediction():
    tracker = ByteTracker(TrackerConfig(min_hits=1))
    rng = np.random.default_rng(0)
    for k in range(20):
        jx, jy, js = rng.normal(0, [1.5, 1.5, 1.0])
        d = _det(100.0 + 3 * k + jx, 100.0 + jy, size=8 + js)
        (out,) = tracker.update([d], None, k / 30)
        np.testing.assert_array_equal(out.box, d.box)
    # A missed frame reports nothing by default, and the predicted box when lost tracks are output.
    tracker = ByteTracker(TrackerConfig(min_hits=1, output={"lost": True}))
    tracker.update([_det(100.0, 100.0)], None, 0.0)
    tracker.update([_det(103.0, 100.0)], None, 1 / 30)
    lost = tracker.update([], None, 2 / 30)[0]
    assert lost.state is TrackState.LOST and lost.center[0] > 103.0


def _two_exit_one_returns(cfg: TrackerConfig) -> tuple[set[int], set[int]]:
    """Two look-alike targets leave over the right edge 36 px apart; after 2 s one comes back at the same
    edge, 40 px below the lower exit and 76 px below the upper one (too far for the ordinary association
    of lost tracks). Returns the IDs before and the IDs of the one that returned."""
    tracker, before, after, k = ByteTracker(cfg), set(), set(), 0
    for k in range(40):
        out = tracker.update([_det(40.0 + 8 * k, 130.0), _det(40.0 + 8 * k, 166.0)], None, k / 30, SIZE)
        before |= {o.track_id for o in out}
    for _ in range(60):
        k += 1
        tracker.update([], None, k / 30, SIZE)
    for j in range(20):
        k += 1
        after |= {o.track_id for o in tracker.update([_det(354.0 - 4 * j, 206.0)], None, k / 30, SIZE)}
    return before, after


def _missed_then_back(cfg: TrackerConfig, gap: int, back_dx: float, sliver: bool = False) -> list[int]:
    """A 12-px target drifting right, missed ``gap`` frames, back ``back_dx`` px from where it was lost."""
    tracker = ByteTracker(cfg)
    ids: list[int] = []
    x = 100.0
    for k in range(20):
        # A fading target's last detection is often a sliver of it.
        size = 3.0 if sliver and k == 19 else 12.0
        ids += [t.track_id for t in tracker.update([_det(x + k, 150.0, size)], None, k / 30, SIZE)]
    for k in range(20, 20 + gap):
        assert tracker.update([], None, k / 30, SIZE) == []
    for k in range(20 + gap, 30 + gap):
        ids += [t.track_id for t in tracker.update([_det(x + 19 + back_dx, 150.0)], None, k / 30, SIZE)]
    return ids


def test_a_target_missed_longer_than_the_lost_buffer_is_re_found_near_where_it_was_last_seen():
    refind = TrackerConfig(max_lost_s=1.0, refind_max_s=4.0, refind_max_dist=0.2)
    # 50 missed frames (past max_lost_s), back 40 px away: the old ID, even after a sliver.
    assert set(_missed_then_back(refind, gap=50, back_dx=40.0)) == {1}
    assert set(_missed_then_back(refind, gap=50, back_dx=40.0, sliver=True)) == {1}
    # Off, the same target comes back as a new one.
    assert set(_missed_then_back(TrackerConfig(max_lost_s=1.0, refind_max_s=0.0), 50, 40.0)) == {1, 2}
    # Beyond the gate (0.2 of the 509-px diagonal), or after refind_max_s (4 s): a new ID.
    assert set(_missed_then_back(refind, gap=50, back_dx=200.0)) == {1, 2}
    assert set(_missed_then_back(refind, gap=130, back_dx=40.0)) == {1, 2}
    # While it waits past max_lost_s it is neither output nor matched by plain association.
    tracker = ByteTracker(TrackerConfig(min_hits=1, max_lost_s=5 / 30, refind_max_s=4.0, output_lost=True))
    tracker.update([_det(100.0, 100.0)], None, 0.0, SIZE)
    states = [tracker.update([], None, k / 30, SIZE) for k in range(1, 8)]
    assert [len(s) for s in states] == [1, 1, 1, 1, 1, 0, 0]
    assert tracker.num_tracks == 1


def _id_at(out, cx: float, tol: float) -> int | None:
    """ID of the output track whose box centre is within ``tol`` px of ``cx`` (None: no such track)."""
    return next((t.track_id for t in out if abs((t.box[0] + t.box[2]) / 2 - cx) < tol), None)


def _ids_after_a_newcomer() -> tuple[int | None, int | None]:
    """A (24 px, ID 1) and B (10 px, overlapping A's right edge, ID 2) are tracked; then B vanishes and
    a small detection appears at A's left edge. Returns the IDs output on A's box and on the newcomer."""
    tracker = ByteTracker(TrackerConfig())
    for k in range(4):
        tracker.update([_det(100, 100, 24), _det(112, 100, 10)], None, k / 30.0)
    out = tracker.update([_det(100, 100, 24), _det(88, 100, 10)], None, 4 / 30.0)
    return _id_at(out, 100, 2.0), _id_at(out, 88, 2.0)


def test_cost_limited_assignment_never_trades_one_good_pair_for_two_mediocre_ones():
    # A keeps its box (cost ~0); B is lost; the newcomer starts tentative (not output yet).
    # (Taking the most pairs under the threshold instead, A's track would jump to the newcomer and
    # B's would take A's box.)
    assert _ids_after_a_newcomer() == (1, None)


def _fast_newcomer_ids(cfg: TrackerConfig) -> list[set[int]]:
    """An 8-px target first seen at 10 fps crosses the image at 15 px a frame (a drone the camera pans
    past). Returns the IDs output on each of its frames."""
    tracker = ByteTracker(cfg)
    return [
        {t.track_id for t in tracker.update([_det(60.0 + 15 * k, 150.0)], None, k / 10, SIZE)}
        for k in range(6)
    ]


def test_a_newborn_track_reaches_its_second_box_before_it_has_a_velocity():
    # Matched once, the track has no velocity: its second box, 15 px on, is within the doubled floor.
    assert _fast_newcomer_ids(TrackerConfig()) == [set(), {1}, {1}, {1}, {1}, {1}]
    # With the plain 24-px floor every box starts another tentative track and nothing is reported.
    assert _fast_newcomer_ids(TrackerConfig(new_track_distance_scale=1.0)) == [set()] * 6


def _stops_while_missed(cfg: TrackerConfig, pan_px: float = 0.0, give_h: bool = True) -> list[int]:
    """A 12-px target flies right at 10 px/frame, stops as the detector loses it for 6 frames (its
    coasting prediction runs on 60 px), and is seen again where it stopped. The camera pans by
    ``pan_px`` per frame (a pure image translation) from the moment it stops."""
    tracker = ByteTracker(cfg)
    ids: list[int] = []
    x = 60.0
    for k in range(15):
        ids += [t.track_id for t in tracker.update([_det(x + 10 * k, 150.0, 12)], None, k / 30, SIZE)]
    stop = x + 10 * 14
    shift = np.array([[1.0, 0.0, pan_px], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    h = Homography(shift, "imu") if give_h else None
    for k in range(15, 21):
        tracker.update([], h, k / 30, SIZE)
    for k in range(21, 30):
        cx = stop + pan_px * (k - 14)
        ids += [t.track_id for t in tracker.update([_det(cx, 150.0, 12)], h, k / 30, SIZE)]
    return ids


def test_a_target_that_stops_while_missed_is_found_where_it_stopped():
    # Re-find off, so only the association itself can keep the ID.
    still = TrackerConfig(refind_max_s=0.0)
    coast = TrackerConfig(refind_max_s=0.0, lost_hypotheses="coast")
    assert still.memory.still_hypothesis  # the default
    ids = _stops_while_missed(still)
    # output from its confirmation, and again from its first detection after the miss
    assert set(ids) == {1} and len(ids) == 15 - (still.min_hits - 1) + 9
    assert set(_stops_while_missed(coast)) == {1, 2}
    # The last-seen point is carried by the homography: the camera pans 4 px/frame meanwhile.
    assert set(_stops_while_missed(still, pan_px=-4.0)) == {1}
    assert set(_stops_while_missed(still, pan_px=-4.0, give_h=False)) == {1, 2}


def _recorded_ids(cfg: TrackerConfig, name: str = "s8_collision.json") -> dict[int, list[int | None]]:
    """Per GT drone, the track ID on it (IoU >= 0.5) in each frame of a recorded sim clip
    (``data/NAME``: detections, ground truth and, where recorded, each frame's homography)."""
    import json
    from pathlib import Path

    from perception.tracking.costs import iou_matrix as _iou

    doc = json.loads((Path(__file__).parent / "data" / name).read_text())
    tracker = ByteTracker(cfg)
    on: dict[int, list[int | None]] = {1: [], 2: []}
    for f in doc["frames"]:
        dets = [Detection(np.array(d[:4]), d[4]) for d in f["dets"]]
        h = Homography(np.array(f["H"])) if f.get("H") is not None else None
        out = tracker.update(dets, h, f["t"], tuple(doc["image_size"]))
        gt = {g[0]: np.array(g[1:5]) for g in f["gt"]}
        for gid in on:
            tid = None
            if gid in gt and out:
                iou = _iou(gt[gid][None], np.array([t.box for t in out]))[0]
                tid = out[int(iou.argmax())].track_id if iou.max() >= 0.5 else None
            on[gid].append(tid)
    return on


def test_size_memory_and_the_still_hypothesis_keep_the_ids_of_two_drones_that_collide():
    """Recorded detector output of S8: a 15-px and a 29-px drone fly into each other at frame ~40 of
    the record, and tumble down as one box that the detector mostly scores low; the small one is
    seen alone again from frame ~73. The big one must keep its ID through the crash."""

    def ids(on, a, b):
        return {t for t in on[a:b] if t is not None}

    on = _recorded_ids(TrackerConfig())
    before, after = ids(on[2], 10, 36), ids(on[2], 48, 70)
    assert len(before) == 1 and after == before
    assert ids(on[1], 10, 36) != before  # and the small one had the other ID
    # Without both (the previous tracker, nor the merged-box policy, which also holds the pair apart
    # here): the small drone's track ends up on the big one.
    old = _recorded_ids(
        TrackerConfig(size_memory=False, lost_hypotheses="coast", refind={"merged": {"enabled": False}})
    )
    assert ids(old[2], 48, 70) == ids(old[1], 10, 36)


def test_a_drone_hidden_behind_another_keeps_its_id_and_the_front_one_keeps_its_own():
    """Recorded detector output of M5 at 30 fps (imu+flow homographies): the camera follows two
    drones; the small one (GT 2) slides behind the big one (GT 1) at frame ~75 of the record, where
    the detector sees one merged box for a few frames, and comes out at ~125. While the big one's
    track was lost for those frames its prediction used to shrink on its Kalman size velocity, so the
    small one's track took the big one's detections and the IDs swapped."""
    on = _recorded_ids(TrackerConfig(), "m5_occlusion.json")
    front = {t for t in on[1] if t is not None}
    hidden_before = {t for t in on[2][:70] if t is not None}
    hidden_after = {t for t in on[2][125:] if t is not None}
    assert len(front) == 1 and len(hidden_before) == 1 and front != hidden_before
    assert hidden_after == hidden_before
    assert sum(t is not None for t in on[1][80:]) > 60  # the front drone stays tracked


def test_a_lost_track_coasts_at_the_size_it_had():
    """A target shrinking as it flies off, then missed: its coasting box keeps its last size."""
    tracker = ByteTracker()
    for k in range(10):
        tracker.update([_det(100.0 + 2 * k, 100.0, size=30.0 - 1.5 * k)], None, k / 30)
    tracker.update([], None, 10 / 30)  # the frame it is missed in was still predicted as tracked
    first = tracker.active_boxes(include_lost=True)[0]
    assert first[2] - first[0] == pytest.approx(30.0 - 1.5 * 10, abs=1.0)
    for k in range(11, 20):
        tracker.update([], None, k / 30)
        box = tracker.active_boxes(include_lost=True)[0]
        assert box[2] - box[0] == pytest.approx(first[2] - first[0], abs=0.01)
    assert (box[0] + box[2]) / 2 > (first[0] + first[2]) / 2 + 2 * 8  # it coasts on its position velocity


def _gimbal_steps(tracker, step_deg, compensate=True):
    """A servo gimbal steps the camera (360 px, f 583 px) right by ``step_deg`` at frame 30 and back at
    frame 60 (30 fps). Target A lies ahead, target B ``step_deg`` to the right at the same height, so
    after the step B is detected exactly where A was. The homography is the exact K R K^-1 of each
    step (``compensate``) or none. Returns {frame: IDs output}."""
    f, c = 583.0, 180.0
    K = np.array([[f, 0, c], [0, f, c], [0, 0, 1.0]])  # noqa: N806
    a = np.radians(step_deg)
    R = np.array([[np.cos(a), 0, -np.sin(a)], [0, 1, 0], [np.sin(a), 0, np.cos(a)]])  # noqa: N806
    away, back = K @ R @ np.linalg.inv(K), K @ R.T @ np.linalg.inv(K)
    ids = {}
    for k in range(90):
        h = None
        if compensate and k in (30, 60):
            h = Homography(away if k == 30 else back, "imu")
        out = tracker.update([_det(c, 150.0, size=10.0)], h, k / 30, SIZE)
        ids[k] = {o.track_id for o in out}
    return ids


@pytest.mark.parametrize("step_deg", [45.0, 114.0])
def test_a_gimbal_step_does_not_hand_a_track_to_the_target_that_takes_its_place(step_deg):
    # T3's servo gimbal steps 45 and 114 deg between two frames (sim_fixtures.suite). After the step
    # another target fills the first one's place in the image; the homography says the first one is
    # out of view (114 deg: behind the camera), so the newcomer gets a new ID, and when the gimbal
    # steps back the first target is found where the homography brings its track back.
    ids = _gimbal_steps(ByteTracker(), step_deg)
    assert set().union(*(ids[k] for k in range(30))) == {1}
    assert set().union(*(ids[k] for k in range(31, 60))) == {2}
    assert set().union(*(ids[k] for k in range(60, 90))) == {1}
    # Uncompensated, the newcomer simply continues the first target's track.
    ids = _gimbal_steps(ByteTracker(), step_deg, compensate=False)
    assert set().union(*ids.values()) == {1}


def _servo_returns(cfg: TrackerConfig) -> set[int]:
    """A servo gimbal steps 45 deg away from a target at frame 30 and back at frame 180 (6 s later),
    each step reported at once, but on the way back the camera slides in over the next frames: the
    target is seen 96 px right of where the homography puts its track, then 8 px a frame closer.
    Returns the IDs output after the step back."""
    f, c = 583.0, 180.0
    K = np.array([[f, 0, c], [0, f, c], [0, 0, 1.0]])  # noqa: N806
    a = np.radians(45.0)
    R = np.array([[np.cos(a), 0, -np.sin(a)], [0, 1, 0], [np.sin(a), 0, np.cos(a)]])  # noqa: N806
    away, back = K @ R @ np.linalg.inv(K), K @ R.T @ np.linalg.inv(K)
    tracker, after = ByteTracker(cfg), set()
    for k in range(260):
        h = Homography(away, "imu") if k == 30 else Homography(back, "imu") if k == 180 else None
        dets = (
            []
            if 30 <= k <= 180
            else [_det(max(c, c + 96.0 - 8.0 * (k - 181)) if k > 180 else c, 150.0, 10.0)]
        )
        out = tracker.update(dets, h, k / 30, SIZE)
        if k > 180:
            after |= {o.track_id for o in out}
    return after


def test_a_target_seen_while_the_servo_still_slides_in_waits_for_the_view_to_settle():
    # Confirmed on its second hit, still 88 px off, the returning target gets a fresh ID; waiting
    # jump_settle_s (0.2 s) after the step, it is matched where the view has settled, and keeps its ID.
    # (A 4-s re-entry window: the 5-s absence makes it an heir's case, not the ordinary association's;
    # the gate stays fixed, which the swept gate would widen by the step's sweep.)
    reentry = {"max_dist": 0.15, "max_s": 4.0, "gate_per_sweep": 0.0}
    assert _servo_returns(TrackerConfig(reentry=reentry, motion={"jump_settle_s": 0.0})) == {2}
    assert _servo_returns(TrackerConfig(reentry=reentry)) == {1}


def test_a_jump_of_the_view_drops_camera_fixed_memory_of_a_track_lost_in_view():
    # A track lost in the middle of the view waits to be re-found where it was last seen. A gimbal
    # step then moves the view 45 deg: a target detected at that image point now is another one.
    f, c = 583.0, 180.0
    K = np.array([[f, 0, c], [0, f, c], [0, 0, 1.0]])  # noqa: N806
    a = np.radians(45.0)
    R = np.array([[np.cos(a), 0, -np.sin(a)], [0, 1, 0], [np.sin(a), 0, np.cos(a)]])  # noqa: N806
    step = Homography(K @ R @ np.linalg.inv(K), "imu")
    for jump_frac, expected in ((0.5, {2}), (0.0, {1})):
        tracker = ByteTracker(TrackerConfig(view_jump_frac=jump_frac))
        for k in range(20):
            tracker.update([_det(c, 150.0, size=10.0)], None, k / 30, SIZE)
        for k in range(20, 60):  # missed for 1.3 s: past max_lost_s, it awaits re-find
            tracker.update([], None, k / 30, SIZE)
        tracker.update([], step, 60 / 30, SIZE)
        ids = set()
        for k in range(61, 70):
            ids |= {o.track_id for o in tracker.update([_det(c, 150.0, size=10.0)], None, k / 30, SIZE)}
        assert ids == expected, jump_frac


@pytest.mark.parametrize(("x_after", "expected"), [(60.0, {1}), (320.0, {2})])
def test_a_jump_carries_the_refind_point_of_a_track_lost_in_view_that_stays_in_view(x_after, expected):
    # Lost at x = 320 and awaiting re-find; the view then jumps 260 px (over half the diagonal), which
    # leaves that point in view at x = 60. A target there is the lost one; one at the old x = 320 is not.
    tracker = ByteTracker()
    for k in range(20):
        tracker.update([_det(320.0, 150.0, size=10.0)], None, k / 30, SIZE)
    for k in range(20, 60):
        tracker.update([], None, k / 30, SIZE)
    jump = np.array([[1.0, 0.0, -260.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    tracker.update([], Homography(jump, "imu"), 60 / 30, SIZE)
    ids = set()
    for k in range(61, 70):
        ids |= {o.track_id for o in tracker.update([_det(x_after, 150.0, size=10.0)], None, k / 30, SIZE)}
    assert ids == expected


def _leaves_clipped_and_returns(tracker) -> tuple[set[int], set[int]]:
    """A 16x12 target flies to the left edge, its boxes clipped by the frame on the way out (16 -> 2 px
    wide, as the detector sees a drone half out of view: M7's second drone), is out of view for 2 s and
    comes back at full size at the same edge. Returns the IDs output before / after."""
    before, after, k = set(), set(), 0
    for k in range(30):
        cx = 120.0 - 6 * k  # its box starts to be clipped at k = 19
        x0, x1 = max(cx - 8.0, 0.0), cx + 8.0
        if x1 - x0 < 2.0:
            break
        d = Detection(np.array([x0, 140.0, x1, 152.0]), 0.8)
        before |= {o.track_id for o in tracker.update([d], None, k / 30, SIZE)}
    for _ in range(60):
        k += 1
        tracker.update([], None, k / 30, SIZE)
    for j in range(20):
        k += 1
        d = Detection(np.array([2.0 + 4 * j, 150.0, 22.0 + 4 * j, 162.0]), 0.8)
        after |= {o.track_id for o in tracker.update([d], None, k / 30, SIZE)}
    return before, after


def test_a_target_whose_boxes_shrink_as_it_leaves_by_the_edge_is_known_again_at_full_size():
    # The Kalman size at exit follows the clipped boxes down to a sliver, which the re-entry size gate
    # (3x either way) would hold against the full-size returnee; the track's remembered size does not.
    before, after = _leaves_clipped_and_returns(ByteTracker())
    assert before == {1} and after == {1}


def test_boxes_the_border_cuts_leave_a_tracks_look_alone():
    # A drone crosses to the left edge with a steady contrast of -0.5; the last boxes, cut by the frame
    # (and their ring with them), read -0.1. Folded in, they would drag the running look and inflate
    # its spread until two drones' looks overlap (M2's darker drone: spread 0.31 instead of 0.09).
    def cross(cfg: TrackerConfig):
        tracker = ByteTracker(cfg)
        for k in range(20):
            x0 = 40.0 - 4 * k  # from k = 10 on the frame cuts the box at x = 0
            d = Detection(np.array([max(x0, 0.0), 146.0, max(x0 + 8.0, 3.0), 154.0]), 0.9)
            d.embedding = np.full(3, -0.5 if x0 > 0 else -0.1)
            tracker.update([d], None, k / 30, SIZE)
        (rec,) = tracker._tracks
        return rec.memory.appearance, rec.memory.appearance_spread()

    look, spread = cross(TrackerConfig())
    assert look == pytest.approx([-0.5] * 3) and spread == pytest.approx(0.0, abs=1e-9)
    look, spread = cross(TrackerConfig(appearance_border_px=0))
    assert look[0] > -0.35 and spread > 0.2
