"""The births policy alone, and through the tracker: persistent low-score chains and the first frame."""

from dataclasses import dataclass, field

import numpy as np
import pytest

from common.config_loading import validate
from common.errors import ConfigError
from perception.tracking import ByteTracker, TrackerConfig
from perception.tracking.config import BirthsConfig
from perception.tracking.motion import HomographyTransformation
from perception.tracking.policies.births import BirthPolicy
from perception.types import Detection

FPS = 30.0


@dataclass
class _Frame:
    boxes: np.ndarray
    scores: np.ndarray
    low: list[int] = field(default_factory=list)
    motion: HomographyTransformation | None = None
    jump: bool = False


def _box(cx, cy, size=20.0):
    return [cx - size / 2, cy - size / 2, cx + size / 2, cy + size / 2]


def _frame(dets, motion=None):
    """``dets``: (cx, cy, score); every one is a leftover low detection (as step 4 leaves them)."""
    boxes = np.array([_box(cx, cy) for cx, cy, _ in dets], dtype=float).reshape(-1, 4)
    scores = np.array([s for _, _, s in dets], dtype=float)
    return _Frame(boxes, scores, low=list(range(len(dets))), motion=motion)


def _none():
    return np.zeros((0, 4))


def _policy(**kw):
    return BirthPolicy(BirthsConfig(**kw), new_track_thresh=0.6)


def test_a_persistent_low_score_target_is_born_after_persist_s_confirmed_with_its_velocity():
    policy = _policy(persist_s=0.5, min_mean_score=0.4)
    born_at = None
    for k in range(40):
        out = policy.select(_frame([(100 + 2.0 * k, 200, 0.45)]), [], 1 / FPS, _none)
        if out.new:
            born_at = k
            assert out.new == [0] and out.confirmed == {0}
            vx, vy = out.velocity[0]
            assert vx == pytest.approx(2.0 * FPS, rel=0.05) and abs(vy) < 1.0
            break
    # Seen at frames 0..15: 15 frame intervals of 1/30 s are the 0.5 s asked for.
    assert born_at == 15


def test_a_one_frame_blip_is_never_born():
    policy = _policy(persist_s=0.5, min_mean_score=0.3)
    rng = np.random.default_rng(3)
    for k in range(90):
        # A blip now and then, each somewhere else, none in two consecutive frames.
        dets = [(float(rng.uniform(50, 600)), float(rng.uniform(50, 450)), 0.55)] if k % 2 == 0 else []
        assert policy.select(_frame(dets), [], 1 / FPS, _none).new == []


def test_a_low_score_detection_that_jumps_around_is_never_born():
    policy = _policy(persist_s=0.5, min_mean_score=0.3)
    rng = np.random.default_rng(4)
    for _ in range(90):
        # Seen every frame, but each time one to three box sizes from where its chain predicts it.
        dets = [(320 + float(rng.uniform(-60, 60)), 240 + float(rng.uniform(-60, 60)), 0.55)]
        assert policy.select(_frame(dets), [], 1 / FPS, _none).new == []


def test_a_chain_whose_mean_score_stays_below_the_bar_is_never_born_and_one_rising_to_it_is():
    policy = _policy(persist_s=0.5, min_mean_score=0.44)
    for _ in range(60):  # persistent clutter, steady at 0.4
        assert policy.select(_frame([(300, 300, 0.4)]), [], 1 / FPS, _none).new == []
    born = [k for k in range(15) if policy.select(_frame([(300, 300, 0.5)]), [], 1 / FPS, _none).new]
    # The same chain, its score now 0.5: born once the window's mean reaches 0.44 (the window
    # holds the 16 detections of the last 0.5 s: 7 of them at 0.5).
    assert born == [6]


def test_detections_below_min_score_or_at_new_track_thresh_start_no_chain():
    policy = _policy(persist_s=0.2, min_mean_score=0.0, min_score=0.3)
    for _ in range(30):
        out = policy.select(_frame([(100, 100, 0.25), (300, 300, 0.7)]), [], 1 / FPS, _none)
        # The 0.7 detection is an ordinary birth (tentative), the 0.25 one nothing.
        assert out.new == [1] and out.confirmed == set() and out.velocity == {}


def test_chains_follow_the_camera_motion():
    """A world-still faint target under a 24 px/frame pan: its chain is carried by the homography."""
    shift = np.array([[1.0, 0.0, -24.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]])
    policy = _policy(persist_s=0.5, min_mean_score=0.4)
    born = []
    for k in range(20):
        out = policy.select(
            _frame([(600 - 24.0 * k, 200, 0.45)], HomographyTransformation(shift)), [], 1 / FPS, _none
        )
        born += [k for _ in out.new]
        if out.new:
            # Still against the world: the chain's velocity is the target's, not the pan's.
            assert np.hypot(*out.velocity[0]) < 5.0
    assert born == [15]
    # The same detections without the camera motion: 24 px a frame is beyond the gate of a chain's
    # second detection (2 x 0.5 x its 20 px), so no chain ever links.
    policy = _policy(persist_s=0.5, min_mean_score=0.4)
    assert not any(
        policy.select(_frame([(600 - 24.0 * k, 200, 0.45)]), [], 1 / FPS, _none).new for k in range(20)
    )


def test_duplicate_chains_on_one_target_give_one_birth():
    policy = _policy(persist_s=0.5, min_mean_score=0.4)
    born = []
    for _ in range(20):
        # The detector's two boxes of one faint target, a pixel apart, both kept every frame.
        born += policy.select(_frame([(200, 200, 0.5), (201, 200, 0.45)]), [], 1 / FPS, _none).new
    assert born == [0]


def test_switched_off_no_chain_is_ever_born():
    policy = _policy(persistent=False)
    for _ in range(60):
        assert policy.select(_frame([(100, 100, 0.55)]), [], 1 / FPS, _none).new == []


def test_a_jump_of_the_view_drops_the_chains():
    policy = _policy(persist_s=0.5, min_mean_score=0.4)
    for _ in range(14):
        assert policy.select(_frame([(100, 100, 0.5)]), [], 1 / FPS, _none).new == []
    jumped = _frame([(100, 100, 0.5)])
    jumped.jump = True
    assert policy.select(jumped, [], 1 / FPS, _none).new == []
    # The chain starts again at the jump: 15 more frames.
    assert [bool(policy.select(_frame([(100, 100, 0.5)]), [], 1 / FPS, _none).new) for _ in range(15)] == [
        False
    ] * 14 + [True]


def _born_at(policy, score, frames=90, cx=300.0):
    """The frame a still chain scoring ``score`` every frame is born at; None: never."""
    for k in range(frames):
        if policy.select(_frame([(cx, 300, score)]), [], 1 / FPS, _none).new:
            return k
    return None


def test_evidence_rule_a_higher_scoring_chain_is_born_sooner_and_one_below_the_floor_never():
    def policy():
        return _policy(rule="evidence", evidence_floor=0.5, evidence_s=0.01)

    # Evidence (score - 0.5) / 30 per frame, 0.01 needed: 0.58 after 4 detections, 0.54 after 8.
    assert _born_at(policy(), 0.58) == 3
    assert _born_at(policy(), 0.54) == 7
    # Steady clutter just under the floor gathers no evidence, however long it is seen.
    assert _born_at(policy(), 0.48, frames=300) is None
    # The window rule waits its 0.5 s whatever the score.
    assert _born_at(_policy(rule="window"), 0.58) == 15


def test_evidence_rule_needs_three_detections_and_time_below_the_floor_counts_against_a_chain():
    # So little evidence needed that one detection has it: still the third detection at the soonest.
    assert _born_at(_policy(rule="evidence", evidence_floor=0.5, evidence_s=0.001), 0.59) == 2
    policy = _policy(rule="evidence", evidence_floor=0.5, evidence_s=0.01)
    for _ in range(30):  # 1 s at 0.45: evidence -0.05
        assert policy.select(_frame([(300, 300, 0.45)]), [], 1 / FPS, _none).new == []
    # Rising to 0.58 on the same chain: 0.06 to make up at 0.08 / 30 a frame, 23 detections.
    assert _born_at(policy, 0.58) == 22


def test_either_rule_is_born_by_whichever_comes_first():
    def policy():
        return _policy(
            rule="either", persist_s=0.5, min_mean_score=0.55, evidence_floor=0.55, evidence_s=0.01
        )

    assert _born_at(policy(), 0.59) == 7  # by evidence: 0.04 / 30 a frame
    assert _born_at(policy(), 0.555) == 15  # by the window, long before its evidence would do it
    assert _born_at(policy(), 0.5) is None


def test_a_bad_birth_rule_names_the_key():
    with pytest.raises(ConfigError, match="births.rule"):
        validate({"births": {"rule": "sooner"}}, TrackerConfig, "t.yaml")
    with pytest.raises(ConfigError, match="births.evidence_s"):
        validate({"births": {"evidence_s": 0}}, TrackerConfig, "t.yaml")


# -- through the tracker -----------------------------------------------------------------------------


def _det(cx, cy, score, size=20.0):
    return Detection(np.array(_box(cx, cy, size)), score)


def test_the_tracker_reports_a_persistent_faint_target_only_once_born_and_keeps_its_id():
    cfg = TrackerConfig(births={"persist_s": 0.5, "min_mean_score": 0.4})
    tracker = ByteTracker(cfg)
    first = None
    for k in range(60):
        score = 0.45 if k % 3 else 0.35  # below new_track_thresh every frame
        out = tracker.update([_det(100 + k, 200, score)], None, k / FPS, (640, 512))
        if out and first is None:
            first = k
        if first is not None:
            assert [t.track_id for t in out] == [1]  # born once, then matched every frame
    assert first == 15
    # The same target with the policy off is never tracked.
    off = ByteTracker(TrackerConfig(births={"persistent": False}))
    assert not any(off.update([_det(100 + k, 200, 0.45)], None, k / FPS, (640, 512)) for k in range(60))


def test_the_default_tracker_reports_a_faint_target_sooner_the_higher_it_scores():
    def first_reported(score, **births):
        tracker = ByteTracker(TrackerConfig(births=births))
        for k in range(60):
            if tracker.update([_det(100 + k, 200, score)], None, k / FPS, (640, 512)):
                return k
        return None

    # Evidence over the floor of 0.54, 0.005 needed: at 0.58 (0.04 / 30 a frame) born at its 4th
    # detection, reported from there; at 0.55 as the window would; at 0.5 never.
    assert first_reported(0.58) == 3
    assert first_reported(0.58, rule="window") == 15
    assert first_reported(0.56) == 7
    assert first_reported(0.5) is None


def test_a_faint_duplicate_of_a_tracked_target_starts_no_second_track():
    tracker = ByteTracker(TrackerConfig(births={"persist_s": 0.2, "min_mean_score": 0.3}))
    ids = set()
    for k in range(60):
        # A confirmed target, and the detector's faint second box on it: the track takes the
        # better one, the other is left over, but centred on the track it starts no chain.
        dets = [_det(300 + k, 200, 0.9), _det(300 + k, 200, 0.35, size=18.0)]
        ids |= {t.track_id for t in tracker.update(dets, None, k / FPS, (640, 512))}
    assert ids == {1}


def test_first_frame_births_are_confirmed_at_once_and_later_ones_are_not():
    tracker = ByteTracker(TrackerConfig(births={"first_frame": True}))
    out = tracker.update([_det(100, 100, 0.9)], None, 0.0, (640, 512))
    assert [t.track_id for t in out] == [1]
    out = tracker.update([_det(101, 100, 0.9), _det(400, 300, 0.9)], None, 1 / FPS, (640, 512))
    assert [t.track_id for t in out] == [1]  # the newcomer of frame 2 waits for its second hit
    out = tracker.update([_det(102, 100, 0.9), _det(401, 300, 0.9)], None, 2 / FPS, (640, 512))
    assert sorted(t.track_id for t in out) == [1, 2]
    tracker.reset()  # a new run: its first frame again
    assert len(tracker.update([_det(100, 100, 0.9)], None, 10.0, (640, 512))) == 1
    default = ByteTracker(TrackerConfig(births={"first_frame": False}))
    assert default.update([_det(100, 100, 0.9)], None, 0.0, (640, 512)) == []


def test_min_hits_lives_in_the_births_section_and_the_flat_key_still_reads():
    assert TrackerConfig(min_hits=3).births.min_hits == 3 == TrackerConfig(births={"min_hits": 3}).min_hits
    with pytest.raises(ConfigError, match="births.min_hits"):
        validate({"min_hits": 0}, TrackerConfig, "t.yaml")
    with pytest.raises(ConfigError, match="births.persist_s"):
        validate({"births": {"persist_s": 0}}, TrackerConfig, "t.yaml")
    with pytest.raises(ConfigError, match="births.min_mean_score"):
        validate({"births": {"min_mean_score": 1.5}}, TrackerConfig, "t.yaml")
