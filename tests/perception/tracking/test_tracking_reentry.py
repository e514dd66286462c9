import numpy as np
import pytest

from perception.tracking.policies.heir_match import clipped_by_border, exit_point, match_reentries

SIZE = (360, 360)


def test_exit_point_only_at_the_border_and_clipped_to_the_frame():
    assert exit_point(np.array([100.0, 100.0, 110.0, 108.0]), SIZE, 0.05) is None
    # 5 % of 360 = 18 px: a box reaching x1 = 345 has left over the right edge
    assert exit_point(np.array([335.0, 100.0, 345.0, 108.0]), SIZE, 0.05) == (340.0, 104.0, 10.0, 8.0)
    # a prediction already beyond the frame is pinned to the edge where it left
    assert exit_point(np.array([370.0, -20.0, 380.0, -12.0]), SIZE, 0.05) == (360.0, 0.0, 10.0, 8.0)


def test_match_uses_the_nearer_of_exit_point_and_warped_prediction_with_gates():
    exits = np.array([[360.0, 130.0, 8.0, 8.0], [0.0, 200.0, 8.0, 8.0]])
    warped = np.array([[900.0, 130.0, 8.0, 8.0], [180.0, 200.0, 8.0, 8.0]])  # 2nd: the camera swept back
    dets = np.array(
        [
            [350.0, 150.0, 8.0, 8.0],  # 22 px from exit 0
            [185.0, 205.0, 9.0, 7.0],  # 7 px from track 1's warped position, 185 px from its exit
            [20.0, 20.0, 8.0, 8.0],  # near nothing
        ]
    )
    assert sorted(match_reentries(dets, warped, exits, SIZE, 0.3)) == [(0, 0), (1, 1)]
    # a tight gate keeps only the close pair; a size 4x off is never matched
    assert match_reentries(dets, warped, exits, SIZE, 0.02) == [(1, 1)]
    big = dets.copy()
    big[0, 2:] = 32.0
    assert (0, 0) not in match_reentries(big, warped, exits, SIZE, 0.3)


def test_ambiguous_reentry_between_two_exited_tracks_is_refused():
    # Two look-alike drones left over the right edge 35 px apart; one comes back between the exits,
    # 10 px from the lower exit and 26 px from the upper one (the demo M2 case).
    exits = np.array([[360.0, 165.0, 4.0, 6.0], [360.0, 130.0, 8.0, 6.0]])
    warped = exits + np.array([[-40.0, 30.0, 0, 0], [16.0, 36.0, 0, 0]])
    det = np.array([[351.0, 161.0, 7.0, 3.0]])
    assert match_reentries(det, warped, exits, SIZE, 0.3) == [(0, 0)]
    assert match_reentries(det, warped, exits, SIZE, 0.3, ambiguity_ratio=3.0) == []
    # Unambiguous: the second exit is far (over 3x the distance), or alone.
    far = exits.copy()
    far[1, :2] = (360.0, 40.0)
    assert match_reentries(det, warped[:1].repeat(2, 0), far, SIZE, 0.3, ambiguity_ratio=3.0) == [(0, 0)]
    assert match_reentries(det, warped[:1], exits[:1], SIZE, 0.3, ambiguity_ratio=3.0) == [(0, 0)]
    # A second track outside the gate does not make it ambiguous.
    assert match_reentries(det, warped, exits, SIZE, 0.03, ambiguity_ratio=3.0) == [(0, 0)]


def test_a_rival_gone_many_times_as_long_does_not_make_a_recent_reentry_ambiguous():
    # M2 at 30 fps: a drone comes back 0.7 s after it left, 40 px from where the homographies carried
    # its exit point; the other drone, gone 10.8 s, is carried to 111 px away (within 3x the distance).
    nan = float("nan")
    exits = np.array([[nan, nan, 15.0, 7.7], [nan, nan, 14.7, 7.9]])
    warped = np.array([[316.4, 171.4, 5.0, 7.5], [451.0, 234.2, 5.5, 7.4]])
    det = np.array([[345.1, 199.0, 21.6, 6.9]])
    kw = {"ambiguity_ratio": 3.0}
    assert match_reentries(det, warped, exits, SIZE, 0.3, **kw) == []
    ages = np.array([0.67, 10.8])
    assert match_reentries(
        det, warped, exits, SIZE, 0.3, ambiguity_ages=ages, ambiguity_age_ratio=10.0, **kw
    ) == [(0, 0)]
    # A rival gone about as long still counts, and so does one under the 1-s floor's reach.
    for rival_age in (3.0, 9.0):
        ages = np.array([0.67, rival_age])
        out = match_reentries(
            det, warped, exits, SIZE, 0.3, ambiguity_ages=ages, ambiguity_age_ratio=10.0, **kw
        )
        assert out == []
    # The other way round (the far track is the recent one) it is no help either.
    ages = np.array([10.8, 0.67])
    assert (
        match_reentries(det, warped, exits, SIZE, 0.3, ambiguity_ages=ages, ambiguity_age_ratio=10.0, **kw)
        == []
    )


def test_appearance_breaks_the_tie_between_two_candidates_but_vetoes_no_sole_one():
    # M2 at 30 fps: the dark drone comes back 18 px from the edge where the white one left and 70 px
    # from its own carried point. Position picks the white one; the contrast picks the dark one.
    exits = np.array([[0.0, 145.0, 7.0, 6.0], [1.0, 238.0, 5.0, 7.0]])  # white, dark
    warped = np.array([[130.0, 128.0, 7.0, 6.0], [-56.0, 199.0, 5.0, 7.0]])
    det = np.array([[3.0, 163.0, 6.0, 4.0]])
    looks = np.array([[0.25, 0.25, 0.25], [-0.45, -0.42, -0.37]]), np.array([[-0.40, -0.38, -0.33]])
    assert match_reentries(det, warped, exits, SIZE, 0.3) == [(0, 0)]
    assert match_reentries(det, warped, exits, SIZE, 0.3, appearance=(*looks, 0.4)) == [(1, 0)]
    # Alone in the gate, the white one still takes it: appearance only ranks candidates.
    alone = (looks[0][:1], looks[1], 0.4)
    assert match_reentries(det, warped[:1], exits[:1], SIZE, 0.3, appearance=alone) == [(0, 0)]
    # An unknown appearance (NaN) costs nothing.
    unknown = (np.full((2, 3), np.nan), looks[1], 0.4)
    assert match_reentries(det, warped, exits, SIZE, 0.3, appearance=unknown) == [(0, 0)]


def test_appearance_ranks_only_candidates_whose_looks_do_not_overlap():
    # 10 fps, seed 1, M2: the drone coming back 19 px from its own exit point reads closer in contrast
    # to the other drone, which left 123 px away. The two drones' running means are 0.27 apart while
    # each wanders ~0.2 from detection to detection: the contrast cannot tell them apart.
    exits = np.array([[360.0, 76.0, 11.0, 9.9], [360.0, 189.7, 9.6, 6.3]])  # the other drone, its own
    warped = np.full((2, 4), np.nan)
    det = np.array([[343.0, 197.0, 8.0, 8.0]])
    looks = (
        np.array([[-0.365, -0.313, -0.314], [-0.145, -0.209, -0.203]]),
        np.array([[-0.339, -0.314, -0.317]]),
        0.4,
    )
    # Ranked by look regardless, the other drone's better look makes the pair ambiguous: a fresh ID.
    assert match_reentries(det, warped, exits, SIZE, 0.3, ambiguity_ratio=3.0, appearance=looks) == []
    wandering = np.array([0.2, 0.2])
    kw = {"ambiguity_ratio": 3.0, "appearance": looks, "appearance_separation": 1.0}
    assert match_reentries(det, warped, exits, SIZE, 0.3, appearance_spread=wandering, **kw) == [(1, 0)]
    # Two steady looks as far apart decide it.
    steady = np.array([0.05, 0.05])
    assert match_reentries(det, warped, exits, SIZE, 0.3, appearance_spread=steady, **kw) == []
    # A spread not known yet (too few detections) leaves the pair to position.
    unknown = np.array([np.nan, np.nan])
    assert match_reentries(det, warped, exits, SIZE, 0.3, appearance_spread=unknown, **kw) == [(1, 0)]


def test_a_tracks_appearance_spread_is_how_much_its_look_wanders():
    from perception.tracking.state import Memory

    steady, wandering = Memory(), Memory()
    rng = np.random.default_rng(0)
    for k in range(200):
        steady.add_appearance(np.array([-0.3, -0.3, -0.3]))
        # +-0.1 per channel, each detection: a spread of sqrt(3) * 0.1
        wandering.add_appearance(np.array([-0.3, -0.3, -0.3]) + rng.choice([-0.1, 0.1], size=3))
        if k == 2:  # too few detections to know yet
            assert np.isnan(steady.appearance_spread()) and np.isnan(wandering.appearance_spread())
    assert steady.appearance_spread() == pytest.approx(0.0, abs=1e-9)
    assert wandering.appearance_spread() == pytest.approx(np.sqrt(3) * 0.1, rel=0.3)
    assert wandering.appearance == pytest.approx([-0.3, -0.3, -0.3], abs=0.06)


def test_a_candidate_that_looks_far_worse_falls_out_of_the_gate_and_leaves_no_doubt():
    # M2 at 30 fps, 14.7 s: the paler drone comes back 72 px from where the homographies carry its exit
    # point (gone 4.8 s); the darker one left 17 px from there 2.1 s ago. The newcomer reads as the paler
    # one (0.04 off the paler drone's steady look, 0.45 off the darker one's, which wanders 0.31).
    exits = np.array([[0.0, 237.2, 14.7, 7.9], [0.0, 144.7, 7.0, 6.4]])  # paler, darker
    warped = np.array([[-58.8, 198.6, 5.7, 7.8], [130.3, 128.4, 6.1, 6.1]])
    det = np.array([[3.3, 161.8, 6.5, 8.0]])
    trk = np.array([[-0.161, -0.193, -0.174], [-0.446, -0.424, -0.373]])
    look = np.array([[-0.152, -0.166, -0.144]])
    kw = {"ambiguity_ratio": 3.0, "appearance_spread": np.array([0.083, 0.312]), "appearance_separation": 1.0}
    # Weighted 0.4, the darker one's look costs it 0.16 and keeps it in the gate at 1.4x the paler one's
    # cost: ambiguous, a fresh ID.
    assert match_reentries(det, warped, exits, SIZE, 0.3, appearance=(trk, look, 0.4), **kw) == []
    # Weighted 0.8 (the default), it costs 0.36, past the 0.3 gate: the paler drone keeps its ID.
    assert match_reentries(det, warped, exits, SIZE, 0.3, appearance=(trk, look, 0.8), **kw) == [(0, 0)]


def test_a_candidate_whose_size_fits_far_worse_leaves_no_doubt_and_a_sole_one_keeps_its_heir():
    # M7 at 30 fps, 23.9 s (VNNI machine's recording): the big drone, lost 0.3 s before at the left
    # edge (37.9 x 22.1 px), comes back 24 px from where it was last seen at 54.5 x 19.9; the small one
    # (17.4 x 8.7) left that edge 49 px away 2.5 s earlier. Position alone: 2x, ambiguous, a fresh ID.
    exits = np.array([[7.3, 175.3, 37.9, 22.1], [0.0, 140.6, 17.4, 8.7]])  # big (re-find), small
    warped = np.array([[313.4, 171.6, 7.5, 6.1], [np.nan, np.nan, 17.4, 8.7]])
    det = np.array([[30.9, 181.9, 54.5, 19.9]])
    gates = np.array([0.2, 0.3])
    kw = {"ambiguity_ratio": 3.0, "ambiguity_ages": np.array([0.3, 2.5]), "ambiguity_age_ratio": 10.0}
    assert match_reentries(det, warped, exits, SIZE, gates, **kw) == []
    # The small drone's size at exit is 2.7x off (sqrt of the area ratio), the big one's 1.14x: weighted
    # 0.1, the difference of the two logs moves the small one to 3.9x the big one's cost.
    assert match_reentries(det, warped, exits, SIZE, gates, size_weight=0.1, **kw) == [(0, 0)]
    # Size only ranks candidates: the small drone alone in the gate still takes the newcomer.
    alone = match_reentries(det, warped[1:], exits[1:], SIZE, gates[1:], ambiguity_ratio=3.0, size_weight=0.1)
    assert alone == [(0, 0)]


def test_a_box_the_border_cuts_is_sized_by_the_dimension_left_whole():
    exits = np.array([[360.0, 150.0, 30.0, 12.0]])
    warped = np.full((1, 4), np.nan)
    sliver = np.array([[359.0, 155.0, 2.0, 12.0]])  # 2 px of a 30x12 target at the right edge
    cut = clipped_by_border(np.array([[358.0, 149.0, 360.0, 161.0]]), SIZE)
    assert cut.tolist() == [[True, False]]
    assert match_reentries(sliver, warped, exits, SIZE, 0.3) == []  # by area: 0.26x, past the gate
    assert match_reentries(sliver, warped, exits, SIZE, 0.3, det_clipped=cut) == [(0, 0)]
    # the whole dimension still gates: a sliver 4x taller is another target
    tall = sliver.copy()
    tall[0, 3] = 48.0
    assert match_reentries(tall, warped, exits, SIZE, 0.3, det_clipped=cut) == []
    # cut on both axes (a corner) it says nothing about size
    corner = np.array([[359.0, 1.0, 2.0, 2.0]])
    both = clipped_by_border(np.array([[358.0, 0.0, 360.0, 2.0]]), SIZE)
    assert both.tolist() == [[True, True]]
    assert match_reentries(
        corner, warped, np.array([[360.0, 10.0, 30.0, 12.0]]), SIZE, 0.3, det_clipped=both
    ) == [(0, 0)]
