"""The detector's crop sampler oversamples the distance bins and classes its weights name."""

from __future__ import annotations

import numpy as np
import pytest

from common.config_loading import validate
from training.detector_data import FrameCache, sample_from_cache
from training.detector_sampling import clip_classes, frame_probabilities
from training.detector_train import DetectorTrainConfig


def _fake_cache() -> FrameCache:
    """Three clips of 10 frames: a CLOSE bird, a DISTANT bird, a DISTANT helicopter (one box each)."""
    n = 30
    images = np.zeros((n, 32, 32, 1), np.uint8)
    images[:, 0, 0, 0] = np.arange(n)  # the frame index, to tell which frame a crop came from
    clip_idx = np.repeat(np.arange(3), 10)
    box_cls = np.array([1] * 10 + [1] * 10 + [3] * 10)
    return FrameCache(
        images=images,
        box_start=np.arange(n + 1),
        boxes=np.tile(np.array([[10, 10, 20, 20]], np.float32), (n, 1)),
        box_cls=box_cls,
        clip_idx=clip_idx,
        frame_idx=np.tile(np.arange(10), 3),
        clip_names=["IR_BIRD_001", "IR_BIRD_002", "IR_HELICOPTER_001"],
        clip_bins=["CLOSE", "DISTANT", "DISTANT"],
        scale=1.0,
    )


def test_clip_class_is_the_majority_box_class() -> None:
    assert clip_classes(_fake_cache()) == ["bird", "bird", "helicopter"]


def test_no_weights_is_uniform() -> None:
    assert frame_probabilities(_fake_cache(), {}) is None
    assert frame_probabilities(_fake_cache(), {"CLOSE": 1.0}) is None


def test_bin_and_class_weights_multiply() -> None:
    p = frame_probabilities(_fake_cache(), {"DISTANT": 2.0, "helicopter": 3.0})
    per_clip = p.reshape(3, 10).sum(1)
    # weights per clip 1, 2, 2*3 = 6 -> shares 1/9, 2/9, 6/9
    np.testing.assert_allclose(per_clip, [1 / 9, 2 / 9, 6 / 9])


def test_sampler_draws_the_oversampled_frames_that_often() -> None:
    cache = _fake_cache()
    p = frame_probabilities(cache, {"DISTANT": 4.0})  # clip shares 1/9, 4/9, 4/9
    rng = np.random.default_rng(0)
    drawn = []
    for _ in range(900):
        i = int(rng.choice(len(cache), p=p))
        drawn.append(cache.clip_idx[i])
    counts = np.bincount(drawn, minlength=3) / 900
    np.testing.assert_allclose(counts, [1 / 9, 4 / 9, 4 / 9], atol=0.05)
    # and sample_from_cache honours p: with all mass on frame 27 the crop comes from it
    only = np.zeros(len(cache))
    only[27] = 1.0
    s = sample_from_cache(cache, 32, rng, True, only)
    assert len(s.boxes) == 1 and s.cls[0] == 3  # frame 27 is in the helicopter clip


def test_config_rejects_unknown_keys_and_bad_weights() -> None:
    cfg = validate({"sample_weights": {"RGB": {"DISTANT": 2.5, "helicopter": 1.5}}}, DetectorTrainConfig)
    assert cfg.sample_weights["RGB"]["DISTANT"] == 2.5
    for bad in ({"RGBX": {"CLOSE": 2}}, {"IR": {"FAR": 2}}, {"IR": {"CLOSE": 0}}):
        with pytest.raises(Exception, match="sample_weights"):
            validate({"sample_weights": bad}, DetectorTrainConfig)
    with pytest.raises(ValueError, match="unknown sample weight"):
        frame_probabilities(_fake_cache(), {"FAR": 2.0})
