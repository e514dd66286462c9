"""The grouped k-fold: a clip is never split, classes spread over the folds, votes as the runtime."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from evaluation.real_footage import ClipInfo
from perception.classification.config import ClassifierConfig
from perception.types import CLASS_NAMES
from training.classifier_embed_cache import ClipEmbeddings
from training.classifier_kfold import (
    Predictions,
    calibrate,
    clip_bootstrap,
    make_classifier,
    predict_clip,
    size_breakdown,
    stratified_group_folds,
)


def _clip(name: str, cls: str) -> ClipInfo:
    return ClipInfo(name, "IR", cls, 320, 256, 25.0, 100, 1, "DISTANT", "x", Path("v"), Path("l"))


def _emb(clip: str, cls: int, n: int, rng, track: int = 1, noise: float = 0.05) -> ClipEmbeddings:
    base = np.eye(8, dtype=np.float32)[cls]
    e = base + noise * rng.standard_normal((n, 8)).astype(np.float32)
    e /= np.linalg.norm(e, axis=1, keepdims=True)
    return ClipEmbeddings(
        clip,
        e,
        np.full(n, cls),
        np.full(n, track),
        np.arange(n) * 3,
        np.full(n, 12.0, np.float32),
        {track: 3 * n},
    )


def test_folds_keep_each_clip_whole_and_spread_every_class():
    clips = [_clip(f"{c}_{i}", c) for c in CLASS_NAMES for i in range(7 if c == "drone" else 3)]
    folds = stratified_group_folds(clips, 3)
    assert set(folds) == {c.name for c in clips}  # one fold per clip: a clip is never split
    for cls in CLASS_NAMES:
        per_fold = [sum(folds[c.name] == f for c in clips if c.cls == cls) for f in range(3)]
        assert max(per_fold) - min(per_fold) <= 1
    assert stratified_group_folds(clips, 3) == folds  # reproducible


def test_a_track_locks_on_consistent_votes_and_a_confused_clip_counts_as_a_miss():
    rng = np.random.default_rng(0)
    train = [_emb(f"t{c}", c, 40, rng) for c in range(4)]
    clf = make_classifier(train, train)
    cfg = ClassifierConfig()
    out = Predictions.empty()
    predict_clip(_emb("bird_clip", 1, 8, rng), clf, cfg, out)
    # A "helicopter" clip whose crops look like airplanes: wrong per crop and per track.
    confused = _emb("heli_clip", 2, 8, rng, track=2)
    confused.y[:] = 3
    predict_clip(confused, clf, cfg, out)
    assert out.track_true == [1, 3] and out.track_pred == [1, 2]
    # Per crop: right or unknown (the 2nd-percentile open-set threshold), never the other class.
    assert out.crop_pred.count(1) >= 7 and out.crop_pred.count(2) >= 7 and 3 not in out.crop_pred
    lo, hi = clip_bootstrap(out.crop_true, out.crop_pred, out.crop_clip, draws=200)
    assert 0.0 <= lo <= hi <= 1.0


def test_calibration_threshold_is_the_low_percentile_of_best_cosines():
    rng = np.random.default_rng(1)
    e = _emb("c", 0, 200, rng, noise=0.3)
    protos = np.eye(8, dtype=np.float32)[:4]
    thr, temp = calibrate(protos, e.emb, e.y)
    best = (e.emb @ protos.T).max(axis=1)
    assert abs(np.mean(best < thr) - 0.02) < 0.01
    assert 0.005 <= temp <= 0.5


def test_size_breakdown_bins_crops_by_their_box_side():
    p = Predictions([0, 0, 1], [0, 1, 1], ["a", "a", "b"], [5.0, 20.0, 100.0], [], [], [])
    b = size_breakdown(p)
    assert b["0-8 px"]["n"] == 1 and b["0-8 px"]["drone"] == [1, 1.0]
    assert b["16-32 px"]["drone"] == [1, 0.0]
    assert b[">= 64 px"]["bird"] == [1, 1.0]
