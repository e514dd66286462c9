"""Runtime-crop prototypes: rows appended beside the ground-truth-crop ones move a crop that sat
nearer another class's prototype to its own class, the written file keeps every row's source, and
crops of seeds outside the training range are refused."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from bench.class_replay import ScenarioRecord, fit_size_priors
from perception.classification.encoder import l2_normalize
from perception.classification.prototypes import PrototypeClassifier
from perception.types import CLASS_NAMES
from training.sim_encoder_prototypes import SOURCE_RUNTIME, capped, runtime_crops, save, with_runtime_rows


def _base(dim: int = 8) -> PrototypeClassifier:
    return PrototypeClassifier(np.eye(len(CLASS_NAMES), dim, dtype=np.float32), CLASS_NAMES, -1.0, 0.05)


def test_runtime_rows_give_a_shifted_crop_its_own_class(tmp_path):
    base = _base()
    rng = np.random.default_rng(0)
    # Runtime crops of drones (class 0) lie between the drone and bird rows, a little nearer the bird.
    centre = l2_normalize(np.array([0.45, 0.55, 0, 0, 0, 0, 0.7, 0], np.float32))
    emb = l2_normalize(centre + 0.02 * rng.standard_normal((60, 8)).astype(np.float32))
    y = np.zeros(60, np.int64)
    assert (base.predict_indices(emb) == 1).mean() > 0.9  # the ground-truth-crop rows read "bird"
    clf = with_runtime_rows(base, emb, y, k=2, crops_per_prototype=30)
    assert len(clf.prototypes) == len(CLASS_NAMES) + 2 and list(clf.prototype_class[-2:]) == [0, 0]
    probe = l2_normalize(centre + 0.02 * rng.standard_normal((20, 8)).astype(np.float32))
    assert (clf.predict_indices(probe) == 0).all()
    # A true bird crop still reads bird: the base rows stay.
    assert clf.predict_indices(np.eye(1, 8, 1, dtype=np.float32))[0] == 1
    base_path = tmp_path / "base.npz"
    base.save(base_path, crop_size=96, prototype_source=np.array(["sim"] * len(base.prototypes)))
    out = tmp_path / "out" / "p.npz"
    save(clf, str(base_path), out, {"train_crops": [60, 0, 0, 0]})
    with np.load(out) as z:
        assert list(z["prototype_source"]) == ["sim"] * 4 + [SOURCE_RUNTIME] * 2
        assert int(z["crop_size"]) == 96
    again = PrototypeClassifier.load(out)
    assert np.allclose(again.prototypes, clf.prototypes) and out.with_suffix(".json").is_file()


def test_capped_keeps_at_most_n_per_class():
    y = np.array([0] * 50 + [1] * 3 + [3] * 10)
    keep = capped(y, 5)
    assert np.bincount(y[keep]).tolist() == [5, 3, 0, 5]


def test_crops_of_a_tuning_or_held_out_seed_are_refused(tmp_path):
    for seed in (5, 1006):
        path = tmp_path / f"s{seed}.pkl"
        path.write_bytes(
            pickle.dumps({"seed": seed, "modalities": {"thermal": [ScenarioRecord("X3", None)]}})
        )
        with pytest.raises(SystemExit, match="seeds 100-999"):
            runtime_crops([path], "thermal")


def test_size_priors_fit_the_median_and_a_robust_spread():
    rng = np.random.default_rng(1)
    sizes = {"drone": list(0.9 * np.exp(0.3 * rng.standard_normal(4000))), "helicopter": [11.0] * 20}
    fit = fit_size_priors(sizes, min_pairs=100)
    assert set(fit) == {"drone"}  # too few helicopter boxes to fit
    size, sigma, n = fit["drone"]
    assert abs(size - 0.9) < 0.02 and abs(sigma - 0.3) < 0.02 and n == 4000
    # A few boxes merged with a neighbour (4x too large) barely move the fit.
    fit2 = fit_size_priors({"drone": sizes["drone"] + [3.6] * 100})["drone"]
    assert abs(fit2[0] - 0.9) < 0.03 and fit2[1] < 0.34
