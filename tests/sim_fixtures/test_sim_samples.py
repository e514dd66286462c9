"""Random training samples: paired modalities, boxes in bounds, all classes, size range, determinism."""

from __future__ import annotations

import numpy as np

from perception.types import CLASS_NAMES
from sim_fixtures.samples import random_training_sample


def test_random_training_samples_are_diverse_and_consistent():
    rng = np.random.default_rng(123)
    classes = set()
    n_boxes = 0
    sizes = []
    for _ in range(30):
        s = random_training_sample(rng, width=160, height=128)
        for m in ("rgb", "thermal", "pseudo_ir"):
            assert s.images[m].shape == (128, 160, 3)
        for g in s.gt:
            x1, y1, x2, y2 = g.box
            assert 0 <= x1 < x2 <= 160 and 0 <= y1 < y2 <= 128
            classes.add(g.class_name)
            sizes.append(max(x2 - x1, y2 - y1))
            n_boxes += 1
    assert classes == set(CLASS_NAMES)
    assert n_boxes > 20 and min(sizes) <= 4 and max(sizes) >= 30
    a = random_training_sample(np.random.default_rng(9), width=96, height=64)
    b = random_training_sample(np.random.default_rng(9), width=96, height=64)
    assert np.array_equal(a.images["rgb"], b.images["rgb"]) and a.gt == b.gt
