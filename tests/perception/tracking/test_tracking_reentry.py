import numpy as np
import pytest

from perception.tracking.policies.heir_match import exit_point, match_reentries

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
    # The drone coming back 19 px from its own exit point reads closer in contrast
    # to the other drone, which left 123 px away. The two drones' running means are 0.27 apart while
    # each wanders ~0.2 from detection to detection: the contrast cannot tell them apart.
    exits = np.array([[360.0, 76.0, 11.0, 9.9], [360.0, 189.7, 9.6, 6.3]])  # the other drone, its own
    warped = np.full((2, 4), np.nan)
    det = np.array([[343.0, 197.0, 8.0, 8.0]])
    looks = (
        np.array([[-0.365, -0.313, -0.314], [-0.145, -0.209, -0.203]]),
        np.array([[-0.339, -0.314, -0.317]]),
        1.0,
    )
    # Ranked by look regardless, the other drone's better look hands the newcomer its ID.
    assert match_reentries(det, warped, exits, SIZE, 0.3, appearance=looks) == [(0, 0)]
    wandering = np.array([0.2, 0.2])
    kw = {"appearance": looks, "appearance_separation": 1.0}
    assert match_reentries(det, warped, exits, SIZE, 0.3, appearance_spread=wandering, **kw) == [(1, 0)]
    # Two steady looks as far apart decide it.
    steady = np.array([0.05, 0.05])
    assert match_reentries(det, warped, exits, SIZE, 0.3, appearance_spread=steady, **kw) == [(0, 0)]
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
