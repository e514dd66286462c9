"""Per-crop accuracy by class and box size (training/sim_encoder_eval.py)."""

from __future__ import annotations

import numpy as np

from training.sim_encoder_eval import format_table, size_bin_table, subsample


def test_each_crop_counts_in_its_class_and_size_bin_and_unknown_counts_wrong():
    # drone, bird, airplane, helicopter = 0, 1, 2, 3
    y = np.array([3, 3, 3, 3, 0, 0, 1])
    size = np.array([20.0, 24.0, 31.9, 5.0, 20.0, 64.0, 8.0])
    pred = np.array([3, 0, -1, 3, 0, 0, 1])
    t = size_bin_table(y, pred, size)
    assert t["bins"]["helicopter"]["16-32"] == [1, 3]
    assert t["bins"]["helicopter"]["0-8"] == [1, 1]
    assert t["bins"]["drone"]["16-32"] == [1, 1] and t["bins"]["drone"][">=64"] == [1, 1]
    assert t["bins"]["bird"]["8-16"] == [1, 1]
    assert t["bins"]["airplane"]["16-32"] == [0, 0]
    assert t["accuracy"] == round(5 / 7, 4)
    text = format_table({"ir": t})
    assert "1/3 (0.33)" in text and "helicopter" in text


def test_the_subsample_keeps_at_most_n_per_class_and_every_array_aligned():
    y = np.array([0] * 50 + [3] * 5)
    crops = {"y": y, "size_px": np.arange(55.0)}
    s = subsample(crops, 10)
    assert np.bincount(s["y"]).tolist() == [10, 0, 0, 5]
    assert np.array_equal(y[s["size_px"].astype(int)], s["y"])
