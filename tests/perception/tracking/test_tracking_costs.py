import numpy as np

from perception.tracking.costs import linear_assignment


def test_one_good_pair_is_not_traded_for_two_mediocre_ones():
    # Costs from sim:M5 at 10 fps, frame 148: rows = the big drone's confirmed track and the small
    # drone's lost track (hidden behind the big one), cols = the small drone's detection as it
    # reappears and the big drone's. Forcing both rows to match hands each the other's detection.
    cost = np.array([[0.76, 0.11], [0.88, 0.40]])
    matches, free_rows, free_cols = linear_assignment(cost, 0.8)
    assert matches == [(0, 1)] and free_rows == [1] and free_cols == [0]
    matches, _, _ = linear_assignment(cost, 0.8, most_matches=True)
    assert sorted(matches) == [(0, 0), (1, 1)]


def test_two_pairs_are_kept_when_together_they_cost_less_than_leaving_two_ends_unmatched():
    cost = np.array([[0.30, 0.10], [0.90, 0.35]])
    matches, free_rows, free_cols = linear_assignment(cost, 0.8)
    # (0,0)+(1,1) = 0.65 against 0.10 + 0.8 for the single best pair
    assert sorted(matches) == [(0, 0), (1, 1)] and free_rows == [] and free_cols == []


def test_pairs_over_the_threshold_are_never_matched_and_empty_inputs_are_fine():
    matches, free_rows, free_cols = linear_assignment(np.array([[0.9, 0.85], [0.81, 0.95]]), 0.8)
    assert matches == [] and free_rows == [0, 1] and free_cols == [0, 1]
    assert linear_assignment(np.zeros((0, 3)), 0.8) == ([], [], [0, 1, 2])
    matches, free_rows, free_cols = linear_assignment(np.array([[0.2], [0.1], [0.5]]), 0.8)
    assert matches == [(1, 0)] and free_rows == [0, 2] and free_cols == []
