"""Configuration of the BYTE tracker."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from common.config_loading import StrictModel


class TrackerConfig(StrictModel):
    """BYTE association thresholds, track life cycle and Kalman noise.

    Costs are in [0, 1]; a pair is matched only when its cost is at most the stage's threshold.
    ``cost="iou"`` is 1 - IoU; ``"iou+distance"`` averages 1 - IoU with the centre distance
    normalised by max(box diagonal, ``distance_min_px``) (saturating at 1), which keeps small,
    non-overlapping boxes associable.
    """

    high_thresh: float = Field(0.5, ge=0.0, le=1.0, description="detections >= this are 'high'")
    low_thresh: float = Field(0.1, ge=0.0, le=1.0, description="detections below this are dropped")
    new_track_thresh: float = Field(0.6, ge=0.0, le=1.0, description="min score to start a track")
    match_thresh: float = Field(0.8, ge=0.0, le=1.0, description="max cost, high dets vs tracks")
    low_match_thresh: float = Field(0.5, ge=0.0, le=1.0, description="max cost, low dets vs tracks")
    tentative_match_thresh: float = Field(0.7, ge=0.0, le=1.0)
    cost: Literal["iou", "iou+distance"] = "iou+distance"
    # "warped": predictions follow the homography (world-fixed targets); "warped+raw": also try the
    # unwarped prediction (a target the camera follows) and match on the cheaper (see byte.py).
    # Moving-camera scenarios M1-M7 + T1/T2, imu+flow, RGB HOTA: 58.11 -> 59.34 at 30 fps (10 s each),
    # 45.77 -> 47.12 at 10 fps; IDSW 12 -> 10 at 30 fps.
    motion_hypotheses: Literal["warped", "warped+raw"] = "warped+raw"
    # Lost tracks compete for high detections with the confirmed ones ("with_confirmed", ByteTrack) or
    # take only what the confirmed ones left ("after_confirmed", DeepSORT's matching cascade: a track
    # seen last frame usually predicts better than one coasting). Not the default: it fixes S8 (two
    # drones collide and, as they separate, one's coasting prediction took the other's detection: HOTA
    # 46.6 -> 52.7, IDSW 2 -> 1; suite RGB 60.39 -> 60.62, IDSW 6 -> 5), but on the held-out seed 1 of
    # the suite it loses M6 (64.4 -> 58.8, IDSW 0 -> 2: a big drone missed for a frame takes the small
    # one's detection from its coasting track) and RGB falls 59.38 -> 59.10; thermal equal on both.
    lost_tracks: Literal["with_confirmed", "after_confirmed"] = "with_confirmed"
    # "most_matches": the largest number of pairs under the stage's threshold, cheapest among those;
    # "cost_limited": an unmatched track/detection pair costs the threshold, as ByteTrack's
    # lap.lapjv(cost_limit=thresh), so one good pair is never traded for two mediocre ones. Seed 2's M6
    # at 10 fps: the big drone's track (cost 0.29 to its box) took the small drone's box at 0.68 so
    # that the small one's lost track could take the big box from its still hypothesis at 0.65, and
    # the IDs traded (imu+flow 42.4 -> 56.6); seed 3's M7 the same (45.0 -> 62.8). Nothing else moved
    # in the ablation replays of seeds 0-4 or the 8-s suite. Real IR clips 66.17 -> 65.98 (bird flocks,
    # same ID switches), RGB unchanged; most_matches was the default until 2026-12-20.
    assignment: Literal["most_matches", "cost_limited"] = "cost_limited"
    # Size memory: a detection is priced against the predicted box and against the same box at the
    # track's median size over its recent matched detections, and pays the worse of the two. The
    # Kalman size follows every matched box, so a few frames on a merged detection (two drones seen as
    # one) or a tumbling target inflate or collapse it and it then fits any box; the median does not.
    # With lost_hypotheses below it fixes S8 of the suite (two drones collide and tumble as one box;
    # see docs/RESULTS.md, simulated suite).
    size_memory: bool = True
    # Lost tracks are predicted by coasting on their velocity ("coast") and, with "coast+still", also
    # standing where they were last seen (carried into the current image by the homography, at the
    # remembered size): a target that stops (a crash, a hover, a drone tumbling after a collision)
    # is otherwise sought where its stale velocity has carried it. The still hypothesis pays
    # still_penalty on top of its cost, as the less likely one: a bird flock in the held-out thermal
    # render (seed 1, X1) swapped two IDs without it (0.05-0.1 give the same suite numbers, 0.2
    # loses S8 again).
    lost_hypotheses: Literal["coast", "coast+still"] = "coast+still"
    still_penalty: float = Field(0.1, ge=0.0, le=1.0, description="cost added to the still hypothesis")
    distance_min_px: float = Field(24.0, gt=0.0, description="floor of the distance normaliser")
    # A track matched once has no velocity: at 10 fps a small drone the camera pans past moves ~18 px a
    # frame in the image whatever its size, and with the 24-px floor its second box was out of reach,
    # so it was born again every frame and reported late or never (seed 2's M1: four births in a row).
    # Tracker replays of the ego-motion ablation, 2026-12-20, seeds 0-4 at 10 fps (attitude errors on
    # seeds 0, 3, 4): imu+flow mean 56.78 -> 58.43, none 51.51 -> 55.27; 30 fps and the 8-s suite
    # within 0.07. 1.5 gains half as much; 3 loses seed 0's M1 (a newborn takes a neighbour's box).
    new_track_distance_scale: float = Field(
        2.0, ge=1.0, description="distance_min_px is this many times larger for a track matched once"
    )
    # A soft size term: a pair pays this x |log| of the square root of the area ratio between the
    # detection and the track's remembered size (size_memory). Seed 2's M7 at 10 fps: a big drone's
    # track cost 0.531 to a small drone's box against 0.538 to its own, and the two IDs traded for 21 s
    # (M7 with compensation 45.3 -> 71.2, with the rest of this change). 0.02 cost the held-out thermal
    # seed 1 a second ID switch on M2 (drone slivers at the edge); 0.01 keeps it. 0 = off.
    size_cost_weight: float = Field(
        0.01, ge=0.0, le=1.0, description="cost per |log| of the linear size ratio to the remembered size"
    )
    # 2, as ByteTrack itself (a track is activated by its second match). Against 3 (tracker replays of
    # recorded detections): 8-s suite RGB 60.87 -> 61.21, thermal 50.64 -> 51.27, held-out seed 1
    # 60.12 -> 60.68 / 46.22 -> 46.94 with no scenario over 1 switch; real clips (3 s) IR 65.13 ->
    # 66.17, RGB 62.43 -> 63.09; every ego-motion ablation row up (docs/RESULTS.md).
    min_hits: int = Field(2, ge=1, description="hits for a tentative track to be confirmed")
    tentative_max_misses: int = Field(0, ge=0, description="missed frames before a tentative dies")
    # Seconds, not frames (ByteTrack scales its 30-frame buffer by frame_rate / 30 for the same reason):
    # a 10-fps camera kept 3 s of stale coasting in the ordinary association with a frame count.
    max_lost_s: float = Field(
        1.0, ge=0.0, description="seconds a lost track stays in the ordinary association (the lost buffer)"
    )
    # Re-entry: a track lost at (or beyond) the image border is kept this long, and a new track born
    # within reentry_max_dist (fraction of the image diagonal) of where it left, or of where the
    # homography has carried it since, takes its ID once confirmed. Targets that drift out of a panning
    # camera's view and come back keep their ID (M1/M2/M7 otherwise count 1-2 switches each; their
    # absences last 2.3-3.1 s). Longer windows hand IDs to other targets: T2 at 10 fps (4 drones,
    # 71 deg/s turns) lost AssA 61 -> 36 with a 15 s window. 4 -> 6 s (tracker replays of the VNNI
    # machine's recordings, 2026-12-20): after seed 1's gimbal step T3's two drones come back 5.3 s after
    # they left, where the homographies carried them; past 4 s only an heir born there took an ID and
    # both got fresh ones. imu+flow seed 1 at 10 fps 58.67 -> 59.45 (T3 48.7 -> 54.5), at 30 fps 61.98
    # -> 63.28 (M3 61.4 -> 67.5, T3 49.0 -> 54.8); 30 fps full length 63.58 -> 63.89 (M7 56.1 -> 57.8);
    # none seed 1 50.01 -> 50.89 at 10 fps, the other rows, 10 fps with attitude errors and the 8-s
    # suites unchanged. 7-8 s give the same, 10 s loses part of it. Seconds, so the frame rate does not
    # change it. 0 = off.
    reentry_max_s: float = Field(6.0, ge=0.0, description="seconds an exited track waits for re-entry")
    reentry_max_dist: float = Field(0.3, gt=0.0, le=2.0, description="gate, fraction of the diagonal")
    # Past reentry_max_s an exited track leaves the ordinary association (its warped Kalman state has
    # gone stale) but a new track born near its exit point, or near where the homographies have
    # carried that point (multiplied through, never divided: a point behind the camera matches
    # nothing), still takes its ID up to reentry_wait_s. Targets come back after a yaw sweep's far
    # end (T1: 10 s), a full turn (T2: 20 s) or an operator who catches up late (M1: 4.2-4.6 s).
    # Ego-motion ablation, full length, HOTA none / imu+flow: 30 fps 53.21 / 54.19 -> 56.32 / 56.41
    # (IDSW 21 / 19 -> 17 / 13); 10 fps 45.50 / 55.27 -> 46.36 / 57.49; held-out seed 1 at 10 fps
    # 50.88 / 56.83 -> 52.30 / 58.24; the 8-s suite is unchanged to the digit. 0 = reentry_max_s.
    reentry_wait_s: float = Field(
        30.0,
        ge=0.0,
        description="seconds an exited track waits for an heir; "
        "past reentry_max_s only an heir can take its ID",
    )
    # A target coming back over the edge is first seen in part, often at scores below high_thresh,
    # which BYTE gives only to confirmed tracks: its new track, born on one high box, died at the next
    # low one, and no box scored new_track_thresh again for 0.8 s (M7 at 30 fps, 6.9 s: 0.63 cut by the
    # border, then 0.45, 0.55, 0.60, 0.48), by when it had crossed the re-entry gate and took a fresh
    # ID. A tentative track born in a box the border cuts (within appearance_border_px of it), with a
    # claim on a track that left, is matched against the low detections too. Tracker replays (VNNI
    # machine, 2026-12-20): 30 fps full length imu+flow 63.89 -> 64.41 (M7 57.8 -> 60.8), none 57.92 ->
    # 57.98; seed 1 at 30 fps 63.33 -> 63.36; 8-s suite RGB 61.21 -> 61.22, thermal 51.27 -> 51.31,
    # seed 1 60.68 -> 60.70; both 10-fps rows unchanged. For claims born inside the view too: 10 fps
    # with attitude errors 60.80 -> 61.37 (T3), but ground clutter the pan swept into the gate, 146 px
    # from where a drone had left, confirmed on low boxes and took its ID (8-s suite M7 73.9 -> 67.6).
    # A missed frame's grace for claims instead cost 10-fps M2 55.4 -> 52.1.
    heir_low_match: bool = Field(
        True,
        description="a new track born in a box the border cuts, claiming a track that left, takes low "
        "detections too",
    )
    # Two look-alike targets that left at the same edge: when the second-nearest exited track is within
    # this factor of the nearest one's distance, the newcomer gets a fresh ID instead of a guessed one.
    # The 12-s demo (sim:M2) handed the wrong ID (26 px vs 10 px): HOTA 55.1 -> 62.0; the 8-s suite is
    # unchanged to the digit (RGB 60.39, thermal 49.33). 0 = off.
    reentry_ambiguity_ratio: float = Field(
        3.0,
        ge=0.0,
        description="refuse a re-entry when a second exited "
        "track is within this factor of the best one's distance",
    )
    # A rival that left many times longer ago than the best candidate (at least 1 s) does not make that
    # candidate ambiguous: after 10 s its carried exit point says little about where it is. M2 at 30 fps
    # (two look-alike drones that leave and come back 5-10 s apart): a drone back 0.7 s after it left,
    # 40 px from its carried exit point, was refused because the other one, gone 10.8 s, lay 111 px off.
    # Ego-motion ablation by tracker replay, imu+flow: 30 fps 60.95 -> 61.32 (M2 38.0 -> 42.4), 10 fps
    # with attitude errors 56.18 -> 56.83; every "none" row, seed 1 and the 8-s suites unchanged.
    reentry_ambiguity_age_ratio: float = Field(
        10.0,
        ge=0.0,
        description="a rival gone more than this many times as long as the best re-entry candidate "
        "is no rival (0 = every rival counts)",
    )
    # Re-find: a track lost inside the view (missed detections, an occlusion) longer than max_lost_s
    # is kept up to refind_max_s, and a new track confirmed within refind_max_dist (fraction of the
    # image diagonal) of where it was last seen (at its median recent size), or of its prediction, takes
    # its ID: the heir rule of re-entry. Sim suite (8 s, 18 scenarios): RGB X1 (birds round a drone the
    # detector keeps losing) IDSW 3 -> 1, M7 1 -> 0; thermal 50.26 -> 50.59, IDSW 3 -> 1; pseudo-IR
    # 49.48 -> 49.40; on the held-out seed 1, RGB S4 52.1 -> 56.7 and nothing else moved. It is also
    # sought where its image velocity at loss carries it (a target the camera follows moves on in the
    # image, not in the world): ego-motion ablation, full length, imu+flow 56.41 -> 57.52 at 30 fps
    # (M5, two drones the camera follows, one hidden behind the other for a second: 58.13 -> 65.66),
    # 57.49 -> 58.57 at 10 fps; "none", the 8-s suite and the held-out seed 1 unchanged. 0 = off.
    refind_max_s: float = Field(4.0, ge=0.0, description="seconds a track lost in view waits to be re-found")
    refind_max_dist: float = Field(0.2, gt=0.0, le=2.0, description="re-find gate, fraction of the diagonal")
    # A homography that moves the image centre farther than this fraction of the diagonal (or turns
    # it behind the camera) is a jump of the view: a gimbal step, which a servo mount reports as one
    # (its commanded angle). Whatever the camera-fixed memory holds (exit and last-seen points,
    # image-motion coasts, the unwarped prediction) means nothing across it, and a track it carries
    # out of view waits for re-entry only where the homographies put it, not where it was in the old
    # image, which a new target now fills. 0 = off.
    view_jump_frac: float = Field(
        0.5,
        ge=0.0,
        description="a homography moving the image centre farther than this fraction "
        "of the diagonal is a jump of the view (0 = off)",
    )
    # A newcomer's first box is a poor guide to which exited track it is while a servo's camera still
    # slides to the angle the telemetry reports (smeared, or not yet where it will be). "settling":
    # a tentative track without an heir claim is matched against the exited tracks again at each hit
    # while the view settles after a jump (jump_settle_s); "each_hit": at each hit until confirmed,
    # always; "birth": at its first detection only. Always (each_hit) cost the flow-only ablation row
    # at 10 fps (T2 on seed 1 67.6 -> 56.9: flow-carried exit points drift, and more tries find more
    # wrong heirs) and gained only where the view had jumped.
    reentry_match: Literal["birth", "settling", "each_hit"] = Field(
        "settling", description="when a tentative track is matched against exited tracks"
    )
    # Only servo mounts make jumps (they report the angle they were sent to, at once), and their camera
    # is still on its way for the next 0.1-0.3 s: newcomers seen in that slide wait to be confirmed
    # until the view has settled, so that they can take the ID of a track the step carried away.
    jump_settle_s: float = Field(
        0.2, ge=0.0, description="after a jump of the view, new tracks wait this long to be confirmed"
    )
    # Which exit cue a track that left the view waits at. A target that holds still in the world while
    # the camera turns away comes back where the homographies carry its exit point, never at the edge
    # where it left, which is where the next target the sweep brings in enters. When the ego-motion
    # explains its image motion (its motion against the world, over its last hits, is below this
    # fraction of its motion in the image), its camera-fixed exit point is dropped and only the carried
    # one is kept, unless what was left would carry it out of the re-entry gate within reentry_max_s
    # (a target that flies on may come back anywhere, its exit edge included). A camera that follows
    # its target (small image motion, large world motion) or no compensation (both motions the same)
    # keeps both. Ego-motion ablation, imu+flow: T1 at 30 fps 38.37 -> 51.13 (its third drone, first
    # seen at the edge where the first left, took the first's ID); 10 fps with attitude errors
    # 56.63 -> 59.23; seed 1 at 10 fps 58.01 -> 58.35; the none rows unchanged; the 8-s suite RGB
    # 61.21 -> 61.03 (M2). 0 = off (both always).
    exit_world_frac: float = Field(
        0.5,
        ge=0.0,
        le=1.0,
        description="a track leaving the view whose world motion is below this fraction of its image "
        "motion waits only where the homographies carry it (0 = off)",
    )
    # A camera that follows its target catches up with it within seconds (M1's operator: 4.2-4.6 s);
    # a track gone longer comes back, if at all, where the homographies carry its exit point (a sweep's
    # far end, a full turn), and its camera-fixed exit point only makes newcomers at that edge look
    # ambiguous or hands them its ID. Without compensation the carried point is the exit point, so
    # nothing changes there. Seed 1 at 10 fps, imu+flow 58.35 -> 58.71, 30 fps full length 61.07 ->
    # 61.26; 4 s cost M1 (71.1 -> 50.7), 8-10 s agree, 15 s loses the gain. 0 = kept as long as the
    # track waits.
    exit_camera_max_s: float = Field(
        8.0,
        ge=0.0,
        description="seconds the camera-fixed exit point of a track that left the view stays a "
        "re-entry cue (0 = as long as it waits)",
    )
    # A track out of view past reentry_max_s waits for an heir where the homographies carry its exit
    # point. When that point has been inside the view this long and the track was not seen there, it
    # did not hold still: it is dropped, rather than handing its ID to whatever passes there later
    # (the other drone of seed 1's M2 at 10 fps: imu+flow 58.71 -> 59.28; nothing else moved; 1.5-2 s
    # agree, 3-4 s gain less). 0 = off.
    exit_refute_s: float = Field(
        2.0,
        ge=0.0,
        description="a track waiting past reentry_max_s whose carried exit point has been in view "
        "this long without it is dropped (0 = off)",
    )
    # Within reentry_max_s the same finding (its carried exit point in view exit_refute_s, and nobody
    # there) says a target that seemed to hold still flew on: the edge it left by, held back by
    # exit_world_frac, is its cue again, and the carried point no longer. Seed 1's M2 at 10 fps: a drone
    # back 4.8 s later by the edge it left (its carried point 250 px inside the view) kept its ID.
    # Tracker replays (VNNI machine, 2026-12-20): imu+flow seed 1 at 10 fps 59.45 -> 59.47, at 30 fps
    # 63.28 -> 63.33 (M2 IDSW 3 -> 2); 30 fps full length, 10 fps with attitude errors, the "none" rows
    # and the 8-s suites unchanged to the digit. A jump of the view forgets the held-back edge with the
    # rest of the camera-fixed memory.
    exit_edge_on_refute: bool = Field(
        True,
        description="a track whose carried exit point is refuted within its re-entry window waits at "
        "the edge it left by again (false: it waits only where nobody found it)",
    )
    # Within the window a swept view refutes sooner: a camera panning back fast carries the point
    # across the whole view in about a second (seed 2's M1 at 30 fps: 1.0 s in view, then out by the
    # far side), and 2 s of exit_refute_s let that pass, so the drone, back 2.9 s after it left by the
    # edge it left, got a fresh ID each of the two times (M1 52.1 -> 71.8, as without compensation).
    # Refuting there only restores the exit edge as a cue and drops the carried point; a waiting
    # track past its window keeps exit_refute_s, since dropping it is final (seed 0's M3: a drone
    # behind the buildings for 11 s is found where it was carried; at 0.5 s it lost its ID there,
    # 64.3 -> 56.5). 0.3-0.5 s agree; 1 s is too slow for that sweep. Tracker replays, 2026-12-20.
    exit_edge_refute_s: float = Field(
        0.5,
        gt=0.0,
        description="seconds a carried exit point within the re-entry window must be in view without "
        "its track before the edge it left by is its cue again (exit_edge_on_refute)",
    )
    # Position alone cannot tell two drones apart that left by the same edge (M2: one comes back 18 px
    # from the edge where the other left, 70 px from its own carried point). Each detection's contrast
    # against its surroundings (``perception.tracking.appearance``) is kept per track as a running
    # mean, and a re-entry pays this weight times how much worse the candidate's appearance matches
    # than the best-matching candidate in the gate: a tie-breaker between candidates, never a veto of a
    # sole one (a fixed veto gate lost T1 and T3, whose drones change contrast between sky and ground).
    # A candidate that looks far worse can be pushed out of the gate, and then it no longer makes the
    # pair ambiguous. Tracker replays: 30 fps full length, imu+flow, M2 43.44 -> 49.74 with 0.4 (the
    # same for 0.1-0.5); 8-s suite RGB 61.03 -> 61.21 (M2 55.64 -> 59.90) from 0.3 on, thermal
    # unchanged. 0.4 -> 0.8 (no-VNNI machine's recordings, 2026-12-18): M2's paler drone, back 4.8 s
    # after it left, is no longer refused for the darker one that left 17 px from where it came back.
    # 30 fps full length imu+flow 61.32 -> 62.66 and none 51.93 -> 53.51 (M2 42.4 -> 55.8 / 40.6 ->
    # 54.5); seed 1 at 10 fps imu+flow 62.05 -> 63.53 (M2 43.6 -> 58.8); 10 fps with attitude errors,
    # the "none" 10-fps rows and the 8-s suites of both seeds unchanged to the digit. 0.6 keeps the
    # darker one in the gate; 0.7-1.2 give the same 30-fps rows; 1.0 and 1.2 cost 10-fps M7 0.6.
    # 0 = position only.
    reentry_appearance_weight: float = Field(
        0.8,
        ge=0.0,
        description="weight of a re-entry candidate's appearance mismatch relative to the best-matching "
        "one (0 = position only)",
    )
    # The contrast is a weak cue: a drone's wanders 0.1-0.3 (the norm of its per-channel standard
    # deviation) between sky, cloud and ground, about what separates the two drones of one scenario.
    # Ranked regardless, it handed 10-fps M2 (seed 1) drones the wrong candidate, and made their own
    # look ambiguous. So a candidate pays for its look only when the two running means lie farther
    # apart than this times the sum of the two tracks' spreads (means and variances over the same
    # running window). Tracker replays of the no-VNNI machine's recordings (2026-12-18), 0.4 weight:
    # 30 fps full length imu+flow 56.43 -> 58.10 (M7 43.2 -> 55.3, M2 42.4 -> 38.0), none 52.96 ->
    # 53.03; 10 fps with attitude errors 55.97 -> 56.18 / 45.58 -> 45.77; seed 1 at 10 fps 61.64 ->
    # 62.05 (M2 38.4 -> 43.6) / 51.50; 8-s suite RGB 61.46 and thermal 50.91 unchanged. 2.0 comes
    # near switching the cue off (the suite's M2 gain goes); 0.5 keeps the 10-fps losses.
    reentry_appearance_separation: float = Field(
        1.0,
        ge=0.0,
        description="appearance ranks two re-entry candidates only when their running means lie farther "
        "apart than this times the sum of their spreads (0 = always)",
    )
    # A box the frame's border cuts shows part of its target, and the ring its contrast is measured
    # against is cut off too, so its contrast is not the target's look. Folded into the running mean
    # and spread regardless, such boxes (every exit and return at an edge) blurred M2's two drones into
    # one look: the darker one's spread read 0.31, and at its 14.7-s re-entry (30 fps) the two means,
    # 0.39 apart, counted as overlapping, and position handed the paler drone the darker one's ID. Without
    # them the spreads are 0.06 and 0.09 and the means 0.44 apart. Tracker replays of the VNNI machine's
    # recordings (2026-12-20): 30 fps full length imu+flow 61.26 -> 63.58 and none 55.75 -> 57.92
    # (M2 43.4 -> 64.9 / 64.7); 10 fps with attitude errors 59.89 -> 60.80 (M2 46.7 -> 55.4), none
    # unchanged; the held-out seed 1 at 10 fps loses, 59.78 -> 58.67 (T3 55.9 -> 48.7: after a gimbal step
    # two returning drones are refused as ambiguous), none unchanged; 8-s suites unchanged. It applies to
    # a match and to a new track's first detection. 0 = every detection counts.
    appearance_border_px: float = Field(
        1.0,
        ge=0.0,
        description="a detection within this many px of the frame's border adds nothing to its track's "
        "appearance (0 = every one does)",
    )
    # Size, too, breaks ties between re-entry candidates (never a veto: sizes change with range and
    # attitude). M7 at 30 fps: the big drone, lost at the left edge 0.3 s before, comes back 24 px from
    # where it was seen, at 1.14x its size; the small one, 2.7x off in size, left that edge 49 px away:
    # position alone called it ambiguous and the big drone got a fresh ID. Tracker replays of the VNNI
    # machine's recordings (2026-12-20): 30 fps full length imu+flow 59.19 -> 61.26 (M7 43.1 -> 56.1),
    # none 55.38 -> 55.75; seed 1 at 10 fps 58.90 -> 59.78 (T3 49.4 -> 55.9), none unchanged; 10 fps
    # with attitude errors and the 8-s suites unchanged to the digit. 0.05 gains only seed 1; 0.15
    # gives the same compensated rows; 0.2 and more swap 10-fps M7's drones (55.6 -> 42.6). 0 = off.
    reentry_size_weight: float = Field(
        0.1,
        ge=0.0,
        description="weight of a re-entry candidate's size mismatch (|log| of the sqrt-area ratio) "
        "relative to the best-fitting one (0 = position and appearance only)",
    )
    # A target coming back over the edge is first seen in part: a box the border cuts is compared with
    # the size at exit along the dimension left whole (not at all when both are cut). Otherwise a drone
    # that left at 23x9 px and comes back as a 3x3 sliver fails the 3x size gate, is born anew and is
    # confirmed before its box has grown enough to claim the ID: seed 3's M1 at 30 fps fed the ground
    # truth as detections (a detector that sees every visible part) handed out four fresh IDs to its one
    # drone, HOTA 49.7 -> 96.8 (none 58.6 -> 96.9). Tracker replays with the shipped detector (VNNI
    # machine, 2026-12-20), imu+flow / none: seed 1 at 10 fps 60.00 / 53.75 -> 60.37 / 53.85 (M3 59.4
    # -> 65.1), at 30 fps 63.36 / 61.50 -> 63.89 / 61.60 (M2 51.1 -> 56.4); seed 3 at 30 fps 56.88 /
    # 56.64 -> 56.67 / 56.42 (M2: a rival 0.2 % inside the re-entry ambiguity ratio); the other seven
    # ablation recordings and the four 8-s suite recordings unchanged to the digit.
    reentry_clipped_size: bool = True
    # With reentry_match "settling", a newcomer born in a box the border cuts is also matched against
    # the exited tracks again at its next hit, before it is confirmed, as after a jump of the view: a
    # first box of 1x1 px, a drone's first visible corner, fits no size (seed 0's M6 at 30 fps fed the
    # ground truth as detections: a fresh ID for a drone back over the edge it left). Tracker replays
    # with the shipped detector (VNNI machine, 2026-12-20), imu+flow / none: seed 3 at 10 fps with
    # attitude errors 55.74 / 52.44 -> 56.15 / 52.73 (M3 47.0 -> 53.5, none 40.3 -> 45.3); seed 2 at
    # 30 fps none 58.51 -> 60.83 (M7 63.3 -> 69.8); the other ablation recordings and the four 8-s suite
    # recordings unchanged to the digit.
    reentry_retry_cut: bool = True
    reentry_border_frac: float = Field(
        0.05,
        ge=0.0,
        le=0.5,
        description="lost within this fraction of the frame size of "
        "the border counts as having left the view",
    )
    # Reported box of a track matched this frame: the matched detection or the Kalman posterior. On
    # 2-40 px targets the posterior lags size changes and blurs the refined extent: sim suite (8 s,
    # 18 scenarios) HOTA RGB 59.77 -> 60.39, thermal 48.72 -> 49.33 with "detection"; on the held-out
    # seed 1 of the suite 58.76 -> 59.38 and 44.95 -> 45.39. Lost tracks (output_lost) report the
    # prediction either way.
    output_box: Literal["kalman", "detection"] = "detection"
    output_tentative: bool = False
    output_lost: bool = False
    nominal_fps: float = Field(30.0, gt=0.0, description="used when timestamps do not advance")
    std_weight_position: float = Field(1.0 / 20.0, gt=0.0)
    # 4x ByteTrack's 1/160: small drones manoeuvre hard relative to their size (fewer ID switches
    # on the synthetic small-target scene: 39 -> 9 over 4 seeds, neutral on the sim suite).
    std_weight_velocity: float = Field(1.0 / 40.0, gt=0.0)
    min_noise_size_px: float = Field(4.0, gt=0.0, description="box size floor for Kalman noise")
