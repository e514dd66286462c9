"""The suite-frame pool for the simulated camera's detector: training seeds only, boxes per image."""

from __future__ import annotations

import numpy as np
import pytest

from training.detector_simpool import main, render_suite_chunk


def test_a_suite_chunk_pairs_each_image_with_its_frames_boxes() -> None:
    c = render_suite_chunk(100, frames_per_scenario=1, scenarios=["S1", "S7"])
    assert c["images"].shape == (4, 360, 360, 3)  # 2 scenarios x 1 frame x (RGB, thermal)
    starts = c["box_start"]
    assert len(starts) == 5 and starts[-1] == len(c["boxes"]) == len(c["cls"])
    rgb, thermal = slice(starts[0], starts[1]), slice(starts[1], starts[2])
    np.testing.assert_array_equal(c["boxes"][rgb], c["boxes"][thermal])  # one render, both cameras
    th = c["images"][1]
    assert np.array_equal(th[..., 0], th[..., 1])  # thermal is grey in three channels
    b = c["boxes"]
    assert len(b) and np.all(b[:, 2] > b[:, 0]) and np.all(b[:, 3] > b[:, 1])


@pytest.mark.parametrize("seed", [0, 4, 1001, 1016])
def test_tuning_and_held_out_seeds_are_refused(seed: int, tmp_path) -> None:
    with pytest.raises(ValueError, match="training seeds"):
        render_suite_chunk(seed, frames_per_scenario=1, scenarios=["S1"])
    with pytest.raises(SystemExit):
        main(["--suite", "--out", str(tmp_path), "--seeds", f"{seed}-{seed}"])
    assert not list(tmp_path.iterdir())
