"""Configuration of the BYTE tracker: the core's thresholds and buffers, and one section per policy.

Why each default is what it is, with the measurement behind it, is in ``docs/decisions.md``.
Settings of older versions, when they were flat keys, are still read (``LEGACY_KEYS``); alternatives
no default used any more are refused with a message naming the key.
"""

from __future__ import annotations

from typing import Any, Literal

from pydantic import Field, model_validator

from common.config_loading import StrictModel


class KalmanConfig(StrictModel):
    """Constant-velocity Kalman filter over (cx, cy, w, h); noise proportional to the box size."""

    std_weight_position: float = Field(
        1.0 / 20.0, gt=0.0, description="position noise standard deviation per px of box size"
    )
    std_weight_velocity: float = Field(
        1.0 / 40.0, gt=0.0, description="velocity noise standard deviation per px of box size, per frame"
    )
    min_noise_size_px: float = Field(4.0, gt=0.0, description="box size floor in the noise model")
    nominal_fps: float = Field(30.0, gt=0.0, description="frame rate assumed when timestamps do not advance")


class CostConfig(StrictModel):
    """Pair cost: the mean of 1 - IoU and the centre distance over the box diagonal (at most 1)."""

    distance_min_px: float = Field(
        24.0, gt=0.0, description="floor of the distance normaliser, so tiny boxes stay associable"
    )
    new_track_distance_scale: float = Field(
        2.0,
        ge=1.0,
        description="the floor is this many times larger for a track matched once (it has no velocity yet)",
    )
    lost_penalty: float = Field(
        0.1,
        ge=0.0,
        le=1.0,
        description="cost added to a pair whose track missed the last frame: a track seen last frame "
        "predicts better than one coasting (0 = off)",
    )
    own_box_ratio: float = Field(
        1.7,
        ge=0.0,
        description="a track matched to a high-score box whose square-root area differs from its "
        "expected size by more than this factor gives the box back when a low-score box of its own "
        "size is cheaper for it (the low stage then takes that one; 0 = off)",
    )


class OutputConfig(StrictModel):
    """Which tracks :meth:`ByteTracker.update` returns besides the confirmed ones matched this frame."""

    tentative: bool = Field(False, description="also return tentative tracks")
    lost: bool = Field(False, description="also return lost tracks still in the ordinary association")
    box: Literal["detection", "filtered"] = Field(
        "detection",
        description="box of a track matched this frame: 'detection', its matched detection's; "
        "'filtered', the Kalman state after the update (ByteTrack's output), which averages out the "
        "detector's frame-to-frame jitter; a track output without a detection always gets the state",
    )


class MotionConfig(StrictModel):
    """How the camera motion is applied to the tracks."""

    identity_px: float = Field(
        0.0,
        ge=0.0,
        description="a homography moving no corner of the frame by more than this many px is treated "
        "as no motion (0: only the exact identity)",
    )
    follow_hypothesis: bool = Field(
        True,
        description="where the camera's motion changed since the last frame, also predict each track "
        "as keeping its image motion (a target the camera follows; for a track whose velocity is "
        "still its prior, as standing still in the image) and match on the cheaper of that and the "
        "warped prediction",
    )
    follow_min_px: float = Field(
        3.0,
        ge=0.0,
        description="the follow hypothesis is offered where the camera-induced motion at a track "
        "changed by more than this many px since the last frame",
    )
    camera_hypothesis: bool = Field(
        False,
        description="also predict every track without the camera motion (a target the camera "
        "follows) and match on the cheaper of the two predictions",
    )
    view_jump_frac: float = Field(
        0.5,
        ge=0.0,
        description="a homography moving the image centre farther than this fraction of the diagonal "
        "is a jump of the view: camera-fixed memory is dropped (0 = off)",
    )
    jump_settle_s: float = Field(
        0.2, ge=0.0, description="after a jump of the view, new tracks wait this long to be confirmed"
    )


class MemoryConfig(StrictModel):
    """Size and appearance memory of each track."""

    size: bool = Field(
        True,
        description="price a detection also at the track's median recent size and pay the worse",
    )
    max_size_ratio: float = Field(
        6.0,
        ge=0.0,
        description="a track with a remembered size takes no detection whose size (sqrt of the area) "
        "differs from it by more than this factor, either way: one box does not grow or shrink that "
        "much between frames, a look-alike of another size does (0 = no gate)",
    )
    still_hypothesis: bool = Field(
        True, description="also seek a lost track where it was last seen, not only where it coasts"
    )
    still_penalty: float = Field(0.1, ge=0.0, le=1.0, description="cost added to the still hypothesis")
    appearance_border_px: float = Field(
        1.0,
        ge=0.0,
        description="a detection within this many px of the frame's border adds nothing to its "
        "track's appearance (0 = every one does)",
    )


class MergedConfig(StrictModel):
    """A track lost inside a neighbour's box (two targets the detector sees as one) rides with that
    neighbour, and takes one of the boxes back when the box parts, by how the two moved before."""

    enabled: bool = Field(True, description="follow tracks lost inside a neighbour's box (false = off)")
    min_cover: float = Field(
        0.6,
        gt=0.0,
        le=1.0,
        description="share of a just-lost track's predicted box that the detection a neighbour took "
        "must cover for the track to count as inside it",
    )
    max_s: float = Field(
        2.0,
        gt=0.0,
        description="seconds a track rides inside its neighbour's box before it waits as "
        "an ordinary lost track where the box is",
    )
    gate: float = Field(
        1.0,
        gt=0.0,
        description="a box nobody took counts as part of the parting pair when its centre is within "
        "this many times the sum of the pair's typical larger sides of the neighbour's prediction",
    )
    min_score: float = Field(
        0.3, ge=0.0, le=1.0, description="the lowest score a low-score box of the parting pair may have"
    )
    size_weight: float = Field(
        1.0,
        ge=0.0,
        description="at the parting, weight of a box's size mismatch (absolute log ratio of square-root "
        "areas to a track's own before the meeting) against its distance from where the track is "
        "expected (in units of the gate)",
    )


class RefindConfig(StrictModel):
    """Re-find: a track lost inside the view waits for a new track born near it to take its ID."""

    max_s: float = Field(4.0, ge=0.0, description="seconds a track lost in view waits (0 = off)")
    max_dist: float = Field(0.2, gt=0.0, le=2.0, description="gate, fraction of the image diagonal")
    merged: MergedConfig = Field(
        default_factory=MergedConfig, description="tracks lost inside a neighbour's box"
    )


class ReentryConfig(StrictModel):
    """Re-entry: a track that left the view waits for a new track born where it left, or where the
    camera motion has carried that point, to take its ID."""

    max_s: float = Field(
        6.0, ge=0.0, description="seconds an exited track stays in the ordinary association (0 = off)"
    )
    wait_s: float = Field(
        30.0,
        ge=0.0,
        description="seconds an exited track waits for an heir; past max_s only an heir can take "
        "its ID (0 = max_s)",
    )
    max_dist: float = Field(0.3, gt=0.0, le=2.0, description="gate, fraction of the image diagonal")
    gate_per_sweep: float = Field(
        0.05,
        ge=0.0,
        description="a newborn track that no exited track's max_dist gate takes may still become the "
        "heir of one whose gate, widened by this fraction of the image diagonal for every image "
        "diagonal the camera motion has moved the view since it left, holds it and no other newborn, "
        "when no other exited track's widened gate holds it: a carried exit point drifts with the "
        "error of every homography it went through (0 = off)",
    )
    border_frac: float = Field(
        0.05,
        ge=0.0,
        le=0.5,
        description="lost within this fraction of the frame size of the border counts as having left",
    )
    cut_border_px: float = Field(
        1.0, ge=0.0, description="a box within this many px of the frame's border is cut by it"
    )
    retry_while_settling: bool = Field(
        True,
        description="while the view settles after a jump, tentative tracks are matched against the "
        "exited tracks again at each hit",
    )
    appearance_weight: float = Field(
        0.8,
        ge=0.0,
        description="weight of a candidate's appearance mismatch relative to the best-matching one (0 = off)",
    )
    appearance_while_settling: bool = Field(
        False,
        description="also rank candidates by appearance while the view settles after a jump (the "
        "first boxes of a sliding view are smeared, and so is their contrast)",
    )
    appearance_separation: float = Field(
        1.0,
        ge=0.0,
        description="appearance ranks two candidates only when their running means lie farther apart "
        "than this times the sum of their spreads (0 = always)",
    )
    size_weight: float = Field(
        0.1,
        ge=0.0,
        description="weight of a candidate's size mismatch (|log| of the sqrt-area ratio) relative "
        "to the best-fitting one (0 = off)",
    )
    max_size_ratio: float = Field(
        3.0,
        ge=1.0,
        description="a newborn track becomes an exited track's heir only when its size (sqrt of the "
        "area) is within this factor of the size the track left with, either way",
    )
    smaller_size_ratio: float = Field(
        3.5,
        ge=0.0,
        description="a newborn track may be this many times smaller (sqrt of the area) than the size "
        "a track left with and still become its heir: a target coming back into view, or detected "
        "in part, shows a part of itself (0 = max_size_ratio, the same both ways)",
    )
    edge_max_size_ratio: float = Field(
        2.0,
        ge=0.0,
        description="the edge hypothesis takes no detection whose side along the edge differs from the "
        "track's at exit by more than this factor, either way, when another exited track within "
        "max_dist fits the detection's size (sqrt of the area) within it; that one may take it as an "
        "heir (0 = no gate)",
    )
    edge_hypothesis: bool = Field(
        True,
        description="an exited track still in the ordinary association is also sought at the "
        "camera-fixed point where it left, when that point is one of its cues",
    )
    exit_size_max_ratio: float = Field(
        5.0,
        ge=0.0,
        description="a track leaving the view is expected back at its predicted size, at least its "
        "typical detected size, but at the typical size where the prediction is more than this many "
        "times it (stretched by a sharp warp; 0 = no limit)",
    )
    exit_world_frac: float = Field(
        0.5,
        ge=0.0,
        le=1.0,
        description="a track leaving the view whose world motion is below this fraction of its image "
        "motion waits only where the camera motion carries it (0 = off)",
    )
    exit_camera_max_s: float = Field(
        8.0,
        ge=0.0,
        description="seconds the camera-fixed exit point stays a cue (0 = as long as it waits)",
    )
    exit_camera_max_turn: float = Field(
        1.0,
        ge=0.0,
        description="the camera-fixed exit point stops being a cue for good once the camera has turned "
        "away from where the track left: its carried exit point lies more than this many frame widths "
        "(heights) outside the view, or behind the camera (0 = off)",
    )
    exit_refute_s: float = Field(
        2.0,
        ge=0.0,
        description="a track waiting past max_s whose carried exit point has been in view this long "
        "without it is dropped (0 = off)",
    )
    exit_edge_on_refute: bool = Field(
        True,
        description="a track whose carried exit point is refuted within max_s waits at the edge it "
        "left by again",
    )
    exit_edge_refute_s: float = Field(
        0.5,
        gt=0.0,
        description="seconds a carried exit point within max_s must be in view without its track "
        "before the edge it left by is its cue again",
    )


class BirthsConfig(StrictModel):
    """Births: when a detection nobody took starts a track, and when that track is confirmed."""

    min_hits: int = Field(2, ge=1, description="hits for a tentative track to be confirmed")
    first_frame: bool = Field(
        False,
        description="tracks started on the tracker's first frame are confirmed at once (ByteTrack's "
        "activation: no earlier frame could have confirmed them)",
    )
    persistent: bool = Field(
        True,
        description="also start tracks from leftover detections below new_track_thresh that persist: "
        "a chain of them, each where the chain's velocity and the camera motion put it, seen in every "
        "frame, is born confirmed when its scores have shown enough by rule",
    )
    min_score: float = Field(
        0.3, ge=0.0, le=1.0, description="the lowest score a detection of such a chain may have"
    )
    min_mean_score: float = Field(
        0.55, ge=0.0, le=1.0, description="the mean score a chain's detections need over persist_s"
    )
    persist_s: float = Field(
        0.5,
        gt=0.0,
        description="seconds a chain must be seen, frame after frame, to be born (rules window and either)",
    )
    rule: Literal["window", "evidence", "either"] = Field(
        "either",
        description="when a chain is born: 'window', seen for persist_s at a mean score of "
        "min_mean_score; 'evidence', once its detections' excess over evidence_floor, summed over "
        "time, reaches evidence_s (a higher-scoring chain is born sooner, one at the floor never); "
        "'either', by whichever of the two comes first",
    )
    evidence_floor: float = Field(
        0.54,
        ge=0.0,
        le=1.0,
        description="rules evidence and either: the score a chain's detection must exceed to add "
        "evidence; one below it takes evidence away",
    )
    evidence_s: float = Field(
        0.005,
        gt=0.0,
        description="rules evidence and either: the evidence a chain needs to be born, the sum over "
        "its detections of (score - evidence_floor) x the frame interval in seconds (0.005 at a floor "
        "of 0.54: 0.125 s at 0.58, 0.5 s at 0.55)",
    )
    max_shift: float = Field(
        0.5,
        gt=0.0,
        description="a chain's next detection lies within this many box sizes (sqrt of its area, at "
        "least 8 px) of where the chain predicts it; twice that for its second detection",
    )
    max_size_ratio: float = Field(
        1.5, ge=1.0, description="most a chain's box size (sqrt of its area) may change frame to frame"
    )


class TrackerConfig(StrictModel):
    """BYTE thresholds, buffers and life cycle, and the sections of the Kalman filter, the pair cost,
    the output, the camera motion and the four policies (memory, re-find, re-entry, births).

    Scores and costs are in [0, 1]; a pair is matched only when its cost is at most the stage's
    threshold.
    """

    high_thresh: float = Field(0.5, ge=0.0, le=1.0, description="detections >= this are 'high'")
    low_thresh: float = Field(0.1, ge=0.0, le=1.0, description="detections below this are dropped")
    new_track_thresh: float = Field(0.6, ge=0.0, le=1.0, description="min score to start a track")
    match_thresh: float = Field(
        0.8, ge=0.0, le=1.0, description="max cost, high detections vs confirmed and lost tracks"
    )
    low_match_thresh: float = Field(
        0.5, ge=0.0, le=1.0, description="max cost, low detections vs confirmed tracks"
    )
    tentative_match_thresh: float = Field(
        0.7, ge=0.0, le=1.0, description="max cost, leftover high detections vs tentative tracks"
    )
    max_lost_s: float = Field(
        1.0, ge=0.0, description="seconds a lost track stays in the ordinary association"
    )
    kalman: KalmanConfig = Field(default_factory=KalmanConfig, description="Kalman filter noise")
    cost: CostConfig = Field(default_factory=CostConfig, description="pair cost")
    output: OutputConfig = Field(default_factory=OutputConfig, description="which tracks are returned")
    motion: MotionConfig = Field(default_factory=MotionConfig, description="camera motion compensation")
    memory: MemoryConfig = Field(default_factory=MemoryConfig, description="size and appearance memory")
    refind: RefindConfig = Field(default_factory=RefindConfig, description="re-find of tracks lost in view")
    reentry: ReentryConfig = Field(
        default_factory=ReentryConfig, description="re-entry of tracks that left the view"
    )
    births: BirthsConfig = Field(
        default_factory=BirthsConfig, description="births and confirmation of tracks"
    )

    @property
    def min_hits(self) -> int:
        """Hits for a tentative track to be confirmed (``births.min_hits``)."""
        return self.births.min_hits

    @model_validator(mode="before")
    @classmethod
    def _legacy_keys(cls, data: Any) -> Any:
        return upgrade_legacy(data) if isinstance(data, dict) else data


# Flat keys of older versions -> (section, key) today.
LEGACY_KEYS: dict[str, tuple[str, str]] = {
    "std_weight_position": ("kalman", "std_weight_position"),
    "std_weight_velocity": ("kalman", "std_weight_velocity"),
    "min_noise_size_px": ("kalman", "min_noise_size_px"),
    "nominal_fps": ("kalman", "nominal_fps"),
    "distance_min_px": ("cost", "distance_min_px"),
    "new_track_distance_scale": ("cost", "new_track_distance_scale"),
    "output_tentative": ("output", "tentative"),
    "output_lost": ("output", "lost"),
    "view_jump_frac": ("motion", "view_jump_frac"),
    "jump_settle_s": ("motion", "jump_settle_s"),
    "size_memory": ("memory", "size"),
    "still_penalty": ("memory", "still_penalty"),
    "appearance_border_px": ("memory", "appearance_border_px"),
    "refind_max_s": ("refind", "max_s"),
    "refind_max_dist": ("refind", "max_dist"),
    "reentry_max_s": ("reentry", "max_s"),
    "reentry_wait_s": ("reentry", "wait_s"),
    "reentry_max_dist": ("reentry", "max_dist"),
    "reentry_border_frac": ("reentry", "border_frac"),
    "reentry_appearance_weight": ("reentry", "appearance_weight"),
    "reentry_appearance_separation": ("reentry", "appearance_separation"),
    "reentry_size_weight": ("reentry", "size_weight"),
    "exit_world_frac": ("reentry", "exit_world_frac"),
    "exit_camera_max_s": ("reentry", "exit_camera_max_s"),
    "exit_refute_s": ("reentry", "exit_refute_s"),
    "exit_edge_on_refute": ("reentry", "exit_edge_on_refute"),
    "exit_edge_refute_s": ("reentry", "exit_edge_refute_s"),
    "min_hits": ("births", "min_hits"),
}
# Old choices -> (section, key, value) today; a choice missing here is no longer offered.
LEGACY_CHOICES: dict[str, dict[Any, tuple[str, str, Any] | None]] = {
    "motion_hypotheses": {
        "warped+raw": ("motion", "camera_hypothesis", True),
        "warped": ("motion", "camera_hypothesis", False),
    },
    "lost_hypotheses": {
        "coast+still": ("memory", "still_hypothesis", True),
        "coast": ("memory", "still_hypothesis", False),
    },
    "reentry_match": {
        "settling": ("reentry", "retry_while_settling", True),
        "birth": ("reentry", "retry_while_settling", False),
    },
    # What the tracker always does now: accepted, nothing to set.
    "cost": {"iou+distance": None},
    "lost_tracks": {"with_confirmed": None},
    "assignment": {"cost_limited": None},
    "output_box": {"detection": None},
    "tentative_max_misses": {0: None},
    "size_cost_weight": {0.01: None, 0.0: None},
    "heir_low_match": {True: None, False: None},
    "reentry_retry_cut": {True: None, False: None},
    "reentry_clipped_size": {True: None, False: None},
    "reentry_ambiguity_ratio": {3.0: None, 0.0: None},
    "reentry_ambiguity_age_ratio": {10.0: None, 0.0: None},
}


def upgrade_legacy(data: dict[str, Any]) -> dict[str, Any]:
    """``data`` with the flat keys of older versions moved into their sections; a choice no longer
    offered raises ``ValueError`` naming the key."""

    def legacy_choice(key: str) -> bool:  # "cost" was a choice and is now a section
        return key in LEGACY_CHOICES and isinstance(data[key], str | int | float)

    if not any(k in LEGACY_KEYS or legacy_choice(k) for k in data):
        return data
    out = dict(data)
    moved: dict[str, dict[str, Any]] = {}
    for key in list(out):
        if key in LEGACY_KEYS:
            section, new = LEGACY_KEYS[key]
            value = out.pop(key)
            moved.setdefault(section, {})[new] = value
            if key == "appearance_border_px":  # one key served both before
                moved.setdefault("reentry", {})["cut_border_px"] = value
        elif legacy_choice(key):
            value = out.pop(key)
            choices = LEGACY_CHOICES[key]
            if value not in choices:
                raise ValueError(f"tracker.{key}: {value!r} is no longer offered ({_offered(key)})")
            target = choices[value]
            if target is not None:
                moved.setdefault(target[0], {})[target[1]] = target[2]
    for section, values in moved.items():
        current = out.get(section, {})
        if hasattr(current, "model_dump"):
            current = current.model_dump()
        out[section] = {**dict(current), **values}
    return out


def _offered(key: str) -> str:
    choices = LEGACY_CHOICES[key]
    targets = {v[:2] for v in choices.values() if v is not None}
    if targets:
        return ", ".join(f"see tracker.{s}.{k}" for s, k in sorted(targets))
    return f"the tracker always does {next(iter(choices))!r}; remove the key"
