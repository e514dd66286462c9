"""The refinement scorer: a box read to the object's extent scores above the model's loose box."""

from __future__ import annotations

import numpy as np
import pytest

from bench.box_refine_eval import RefineSample, parse_seeds, score
from perception.detection.box_refine import RefineParams


def _sample() -> RefineSample:
    rng = np.random.default_rng(0)
    grey = np.clip(rng.normal(150, 2.0, (120, 160)), 0, 255).astype(np.uint8)
    grey[50:53, 70:76] = 40  # a 6 x 3 px drone
    image = np.dstack([grey] * 3)
    loose = np.array([[66.0, 45.0, 80.0, 58.0]], np.float32)  # the model's ~13 px floor
    return RefineSample(
        "S1", 100, 0, image, loose, np.array([0.9], np.float32), np.array([[70, 50, 76, 53]], np.float32)
    )


def test_refined_boxes_score_above_the_raw_ones() -> None:
    s = [_sample()]
    raw, refined = score(s, None), score(s, RefineParams())
    assert raw["at_0.5"] == 0.0  # the floor box misses the 6 x 3 px truth at IoU 0.5
    assert refined["at_0.75"] == 1.0 and refined["alpha_recall"] == pytest.approx(1.0)
    assert refined["iou_0-12px"] == pytest.approx(1.0)


def test_only_training_seeds_are_rendered() -> None:
    assert parse_seeds("100-102,105") == [100, 101, 102, 105]
    with pytest.raises(SystemExit, match="not training seeds"):
        parse_seeds("0-2")
