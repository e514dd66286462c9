"""The ego-motion bar's ratio: a scenario nothing is detected in, with or without compensation, is
not a loss."""

from bench.ablation import BAR_FLOOR, _ratio


def test_zero_hota_both_ways_is_no_loss_and_a_real_drop_is_one():
    assert _ratio(0.0, 0.0) == 1.0
    assert _ratio(45.0, 50.0) == 0.9 < BAR_FLOOR
    assert _ratio(0.0, 20.0) == 0.0
