"""Synthetic ground truth / predictions shared by the evaluation tests (as fixtures)."""

from __future__ import annotations

import numpy as np
import pytest

from evaluation.sequences import EvalBox, Sequence


def moving_gt(
    name: str = "seq",
    frames: int = 40,
    objects: int = 3,
    seed: int = 0,
    labels: tuple[str, ...] = ("drone", "bird", "airplane", "helicopter"),
) -> Sequence:
    """Objects on straight lines with sizes 10-30 px, each present in a random contiguous span."""
    rng = np.random.default_rng(seed)
    boxes = []
    for k in range(objects):
        x0, y0 = rng.uniform(20, 300, size=2)
        vx, vy = rng.uniform(-3, 3, size=2)
        w, h = rng.uniform(10, 30, size=2)
        start = int(rng.integers(0, frames // 4))
        end = int(rng.integers(3 * frames // 4, frames))
        for f in range(start, end):
            x, y = x0 + vx * f, y0 + vy * f
            boxes.append(EvalBox(f, k + 1, (x, y, x + w, y + h), label=labels[k % len(labels)]))
    return Sequence(name=name, boxes=boxes, num_frames=frames)


def noisy_tracker(
    gt: Sequence,
    seed: int = 1,
    jitter: float = 2.5,
    p_miss: float = 0.1,
    p_fp: float = 0.15,
    switch_every: int = 13,
) -> Sequence:
    """A plausible tracker output: jittered boxes, misses, false positives and periodic ID switches."""
    rng = np.random.default_rng(seed)
    out = []
    for b in gt.boxes:
        if rng.random() < p_miss:
            continue
        d = rng.normal(0, jitter, size=4)
        tid = b.track_id * 100 + (b.frame // switch_every if b.track_id % 2 else 0)
        box = (b.box[0] + d[0], b.box[1] + d[1], b.box[2] + d[2], b.box[3] + d[3])
        out.append(EvalBox(b.frame, tid, box, score=float(rng.uniform(0.3, 1.0)), label=b.label))
    for f in range(gt.num_frames or 0):
        if rng.random() < p_fp:
            x, y = rng.uniform(0, 300, size=2)
            out.append(EvalBox(f, 900 + f % 3, (x, y, x + 15, y + 12), score=float(rng.uniform(0.1, 0.6))))
    return Sequence(name=gt.name, boxes=out, num_frames=gt.num_frames)


@pytest.fixture
def make_gt():
    return moving_gt


@pytest.fixture
def make_tracker():
    return noisy_tracker
