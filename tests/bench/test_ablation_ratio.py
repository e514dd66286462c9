"""The ego-motion bar's ratio: a scenario nothing is detected in, with or without compensation, is
not a loss."""

from bench.ablation import BAR_FLOOR, _ratio


def test_zero_hota_both_ways_is_no_loss_and_a_real_drop_is_one():
    assert _ratio(0.0, 0.0) == 1.0
    assert _ratio(45.0, 50.0) == 0.9 < BAR_FLOOR
    assert _ratio(0.0, 20.0) == 0.0


def test_the_bar_pools_each_seeds_sitl_attitude_scenarios_recorded_apart(tmp_path):
    """T1-T3 and T4-T5 may sit in two recordings of a seed: the bar's ratio of that seed is the one
    of all of them replayed together, as if they had been recorded in one file."""
    from app.config import load_app_config
    from bench.ablation import run_replays
    from bench.tracker_replay import record, save

    cfg = load_app_config(None, {"source": {"fps": 10}})
    recs = record(cfg, ["T1", "T2"], "rgb", 1.5, seed=0)
    apart, together = tmp_path / "apart", tmp_path / "together"
    save({"T1": recs["T1"]}, apart / "A_imuflow_s0.pkl")
    save({"T2": recs["T2"]}, apart / "B_imuflow_s0.pkl")
    save(recs, together / "T_imuflow_s0.pkl")
    got, md = run_replays(apart)
    want, _ = run_replays(together)
    assert got["replay_ratio_per_seed"] == {0: want["replay_median_ratio"]}
    assert got["replay_median_ratio"] == want["replay_median_ratio"]
    assert "seed 0" in md and "together" in md
