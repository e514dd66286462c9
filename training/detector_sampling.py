"""Per-frame sampling weights for the detector's crop sampler: oversample clips by distance bin and class.

Weights are keyed by a distance bin (CLOSE, MEDIUM, DISTANT) or a class name (drone, bird, airplane,
helicopter). A frame's weight is ``weight[clip's distance bin] * weight[clip's class]`` (missing keys
weigh 1), normalised to probabilities over the cache. So a bin weighted 2 gets twice the crops per frame of a
bin weighted 1; with no weights every frame is equally likely, as in the uniform sampler. A clip's class
is the most common class among its labelled boxes (the dataset labels one class per clip).
"""

from __future__ import annotations

import numpy as np

from perception.types import CLASS_NAMES
from training.detector_data import DISTANCE_BINS, FrameCache

SAMPLE_WEIGHT_KEYS = (*DISTANCE_BINS, *CLASS_NAMES)


def clip_classes(cache: FrameCache) -> list[str | None]:
    """Most common box class of each clip in ``cache`` (None for a clip without boxes)."""
    frame_of_box = np.repeat(np.arange(len(cache)), np.diff(cache.box_start))
    clip_of_box = cache.clip_idx[frame_of_box]
    out: list[str | None] = []
    for ci in range(len(cache.clip_names)):
        cls = cache.box_cls[clip_of_box == ci]
        out.append(CLASS_NAMES[int(np.bincount(cls).argmax())] if len(cls) else None)
    return out


def frame_probabilities(cache: FrameCache, weights: dict[str, float]) -> np.ndarray | None:
    """Sampling probability of each cached frame, or None when every weight is 1 (uniform sampling)."""
    unknown = set(weights) - set(SAMPLE_WEIGHT_KEYS)
    if unknown:
        raise ValueError(f"unknown sample weight keys {sorted(unknown)}; use {list(SAMPLE_WEIGHT_KEYS)}")
    if all(v == 1.0 for v in weights.values()):
        return None
    classes = clip_classes(cache)
    per_clip = np.array(
        [
            weights.get(b, 1.0) * (weights.get(c, 1.0) if c else 1.0)
            for b, c in zip(cache.clip_bins, classes, strict=True)
        ],
        np.float64,
    )
    w = per_clip[cache.clip_idx]
    return w / w.sum()
