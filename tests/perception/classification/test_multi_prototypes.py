"""Several prototypes per class: a class is as near as its nearest prototype; files round-trip."""

from __future__ import annotations

import numpy as np
import pytest

from perception.classification.prototypes import PrototypeClassifier
from training.sim_prototypes import add_sim_prototypes, class_prototypes

NAMES = ("drone", "bird", "airplane", "helicopter")


def _unit(*v):
    v = np.asarray(v, np.float32)
    return v / np.linalg.norm(v)


def test_a_second_prototype_claims_what_lies_near_it_and_leaves_the_rest():
    real = np.eye(4, dtype=np.float32)
    # A rendered drone looks like neither real class: it sits nearest the real airplane row...
    rendered_drone = _unit(0.1, 0.0, 0.6, 0.0, 0.79)
    one = PrototypeClassifier(np.pad(real, ((0, 0), (0, 1))), NAMES, 0.3, 0.1)
    assert one.classify(rendered_drone[None])[0].label == "airplane"
    # ...until the drone class gets a prototype where its renders lie.
    protos = np.vstack([np.pad(real, ((0, 0), (0, 1))), _unit(0.0, 0.0, 0.3, 0.0, 0.95)])
    two = PrototypeClassifier(protos, NAMES, 0.3, 0.1, prototype_class=[0, 1, 2, 3, 0])
    cs = two.classify(rendered_drone[None])[0]
    assert cs.label == "drone" and sum(cs.scores.values()) == pytest.approx(1.0)
    # A real airplane is untouched by the new row.
    assert two.classify(np.array([[0, 0, 1.0, 0, 0]]))[0].label == "airplane"
    with pytest.raises(ValueError, match="name each of the 4 classes"):
        PrototypeClassifier(protos, NAMES, prototype_class=[0, 1, 2, 0, 0])


def test_sim_rows_are_added_beside_the_real_ones_and_replaced_on_a_rebuild(tmp_path):
    path = tmp_path / "p.npz"
    PrototypeClassifier(np.eye(4, 8, dtype=np.float32), NAMES, 0.4, 0.2).save(path, crop_size=96)
    rng = np.random.default_rng(0)
    emb = rng.normal(size=(40, 8)).astype(np.float32)
    labels = np.repeat(np.arange(4), 10)
    for _ in range(2):  # the second build replaces the sim rows, it does not stack them
        report = add_sim_prototypes(path, emb, labels, k=2)
    clf = PrototypeClassifier.load(path)
    assert report["real_prototypes"] == 4 and report["sim_prototypes"] == 8
    assert len(clf.prototypes) == 12 and list(clf.prototype_class[:4]) == [0, 1, 2, 3]
    np.testing.assert_allclose(clf.prototypes[:4], np.eye(4, 8), atol=1e-6)
    assert (clf.unknown_threshold, clf.temperature) == pytest.approx((0.4, 0.2))
    with np.load(path) as z:
        assert list(z["prototype_source"]) == ["real"] * 4 + ["sim"] * 8 and int(z["crop_size"]) == 96
    protos, owner = class_prototypes(emb, labels, k=1)
    assert protos.shape == (4, 8) and list(owner) == [0, 1, 2, 3]


def test_the_temperature_is_the_one_that_fits_the_calibration_crops_best():
    from training.sim_prototypes import calibrate_temperature

    clf = PrototypeClassifier(np.eye(4, 8, dtype=np.float32), NAMES, 0.0, 0.23)
    rng = np.random.default_rng(1)
    labels = np.repeat(np.arange(4), 25)
    near = np.eye(4, 8)[labels] + 0.05 * rng.normal(size=(100, 8))
    sharp = calibrate_temperature(clf, near.astype(np.float32), labels)
    noisy = np.eye(4, 8)[labels] + 0.8 * rng.normal(size=(100, 8))
    soft = calibrate_temperature(clf, noisy.astype(np.float32), labels)
    assert sharp < soft  # crops close to their own prototypes earn confident scores, noisy ones do not
    assert clf.temperature == 0.23  # chosen, not applied
