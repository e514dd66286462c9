"""Rendering throughput (slow: run with ``pytest -m slow``; timings need an otherwise idle machine)."""

from __future__ import annotations

import time

import numpy as np
import pytest

from sim_fixtures.samples import random_training_sample
from sim_fixtures.scenario import get_scenario


@pytest.mark.slow
def test_rgb_rendering_rate_at_360():
    sc = get_scenario("S1", seed=0, width=360, height=360, duration_s=4.0)
    sc.render_frame(0)
    t0 = time.process_time()
    for i in range(1, sc.num_frames):
        sc.render_frame(i, ("rgb",))
    per_frame = (time.process_time() - t0) / (sc.num_frames - 1)
    assert per_frame < 1 / 60.0, f"{1 / per_frame:.0f} frames/s of CPU time"


@pytest.mark.slow
def test_training_sample_rate_at_320x256():
    rng = np.random.default_rng(0)
    for _ in range(40):  # fill the texture caches
        random_training_sample(rng)
    t0 = time.process_time()
    for _ in range(100):
        random_training_sample(rng)
    per = (time.process_time() - t0) / 100
    assert per < 1 / 40.0, f"{1 / per:.0f} samples/s of CPU time"
