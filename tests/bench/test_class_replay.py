"""bench.class_replay: a recording replayed through the classify and geometry stages gives the labels
and ranges the pipeline gave, and another classifier over the same recording changes them."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from app.config import load_app_config
from app.runtime.build import REPO_ROOT
from bench.class_range import class_and_range
from bench.class_replay import CachedEncoder, record, replay
from perception.classification.prototypes import PrototypeClassifier
from perception.classification.voting import build_track_classifier


@pytest.fixture(scope="module")
def recorded():
    cfg = load_app_config(None, {"runtime": {"progress": False}, "source": {"fps": 10}}, profile="sim")
    return cfg, record(cfg, ["X1"], "thermal", 1.5, seed=0)


def _rows(seq):
    return sorted(
        (b.frame, b.track_id, b.label, None if b.distance_m is None else round(b.distance_m, 6))
        for b in seq.boxes
    )


def test_replay_reproduces_the_pipelines_labels_and_ranges(recorded, tmp_path):
    cfg, recs = recorded
    path = tmp_path / "rec.pkl"
    path.write_bytes(pickle.dumps({"seed": 0, "modalities": {"thermal": recs}}))
    recs = pickle.loads(path.read_bytes())["modalities"]["thermal"]  # survives a round trip
    runs = replay(recs, cfg, modality="thermal")
    got, want = _rows(runs[0].pred), _rows(recs[0].pred)
    assert got == want
    assert any(r[2] != "unknown" for r in want), "the recording must hold classified tracks"
    assert recs[0].crops and all(c.shape == (96, 96, 3) for c in recs[0].crops.values())
    cr = class_and_range(runs)
    assert cr["tracks"] >= 1 and cr["range_inside_2sigma"] is not None


def _shifted(base: PrototypeClassifier) -> PrototypeClassifier:
    """``base`` with every prototype handed to the next class: the same crops vote for other classes."""
    return PrototypeClassifier(
        base.prototypes,
        base.class_names,
        base.unknown_threshold,
        base.temperature,
        (base.prototype_class + 1) % len(base.class_names),
    )


def test_another_classifier_over_the_same_recording_changes_the_labels(recorded):
    cfg, recs = recorded
    built = build_track_classifier(cfg.classifier, "ir", root=REPO_ROOT)
    base = built.classifier
    shifted = _shifted(base)
    enc = CachedEncoder(built.encoder)
    a = {(b.frame, b.track_id): b.label for b in replay(recs, cfg, enc, base, "thermal")[0].pred.boxes}
    b = {(b.frame, b.track_id): b.label for b in replay(recs, cfg, enc, shifted, "thermal")[0].pred.boxes}
    assert a.keys() == b.keys()
    known = [k for k in a if a[k] != "unknown"]
    assert known and sum(a[k] != b[k] for k in known) > len(known) // 2
    assert np.isfinite(len(enc._cache)) and enc._cache  # each crop embedded once, then looked up


def test_the_error_list_names_exactly_the_wrong_tracks_and_the_crop_report_counts_paired_crops(recorded):
    from bench.class_errors import crop_report, crop_table, wrong_tracks
    from bench.class_range import pairs, track_classes

    cfg, recs = recorded
    built = build_track_classifier(cfg.classifier, "ir", root=REPO_ROOT)
    base = built.classifier
    shifted = _shifted(base)
    enc = CachedEncoder(built.encoder)
    n_read = []
    for clf in (base, shifted):
        runs = replay(recs, cfg, enc, clf, "thermal")
        classes = track_classes(runs[0], pairs(runs[0].gt, runs[0].pred))
        wrong = wrong_tracks("thermal", recs, runs, enc, clf)
        assert {w.track_id for w in wrong} == {t for t, (true, lab) in classes.items() if true != lab}
        for w in wrong:
            assert w.true != w.label and w.frames > 0 and abs(sum(w.crop_shares.values()) - 1) < 1e-6
        rep = crop_report(recs, enc, clf)
        paired = [r for r in crop_table(recs) if r["true"] is not None]
        assert sum(n for _, n in rep["recall"].values()) == len(paired)
        assert sum(n for _, n in rep["by_size"].values()) == len(paired)
        n_read.append(sum(k for k, _ in rep["recall"].values()))
    # Every prototype handed to the next class: fewer crops read their class (a crop, or a track, the
    # shipped prototypes read one class short comes out right, so not all of them turn wrong).
    assert classes and n_read[1] < n_read[0]
