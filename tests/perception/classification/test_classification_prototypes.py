import numpy as np
import pytest

from app.errors import InputError
from perception.classification.prototypes import PrototypeClassifier, build_prototypes
from perception.types import CLASS_NAMES, UNKNOWN_LABEL


def _clustered(rng, n_per, dim=16, noise=0.1):
    centres = np.linalg.qr(rng.normal(size=(dim, 4)))[0].T  # orthonormal class directions
    emb = np.concatenate([centres[c] + noise * rng.normal(size=(n_per, dim)) for c in range(4)])
    return centres, emb, np.repeat(np.arange(4), n_per)


def test_nearest_prototype_and_scores():
    rng = np.random.default_rng(0)
    _, emb, y = _clustered(rng, 50)
    clf = PrototypeClassifier(build_prototypes(emb, y, 4), CLASS_NAMES)
    out = clf.classify(emb)
    pred = np.array([CLASS_NAMES.index(o.label) for o in out])
    assert (pred == y).mean() > 0.98
    for o in out[:5]:
        assert abs(sum(o.scores.values()) - 1.0) < 1e-5
        assert o.confidence == pytest.approx(max(o.scores.values()))
        assert o.scores[o.label] == pytest.approx(o.confidence)


def test_unknown_below_threshold():
    rng = np.random.default_rng(1)
    centres, emb, y = _clustered(rng, 20)
    clf = PrototypeClassifier(build_prototypes(emb, y, 4), CLASS_NAMES, unknown_threshold=0.8)
    # A direction orthogonal to every class is far from all prototypes.
    ortho = rng.normal(size=16)
    ortho -= centres.T @ (centres @ ortho)
    res = clf.classify(np.stack([ortho, centres[2]]))
    assert res[0].label == UNKNOWN_LABEL and res[0].similarity < 0.8
    assert res[1].label == "airplane" and res[1].similarity > 0.8
    assert list(clf.predict_indices(np.stack([ortho, centres[2]]))) == [-1, 2]


def test_save_load_roundtrip_and_override(tmp_path):
    rng = np.random.default_rng(2)
    _, emb, y = _clustered(rng, 10)
    clf = PrototypeClassifier(build_prototypes(emb, y, 4), CLASS_NAMES, 0.3, temperature=0.1)
    clf.save(tmp_path / "p.npz", encoder="x")
    back = PrototypeClassifier.load(tmp_path / "p.npz", expected_dim=16)
    assert back.class_names == CLASS_NAMES and back.unknown_threshold == pytest.approx(0.3)
    assert back.temperature == pytest.approx(0.1)
    np.testing.assert_allclose(back.prototypes, clf.prototypes, atol=1e-6)
    assert PrototypeClassifier.load(tmp_path / "p.npz", unknown_threshold=0.9).unknown_threshold == 0.9


def test_bad_prototype_files(tmp_path):
    with pytest.raises(InputError, match="missing.npz: prototype file not found"):
        PrototypeClassifier.load(tmp_path / "missing.npz")
    rng = np.random.default_rng(3)
    _, emb, y = _clustered(rng, 5)
    good = tmp_path / "good.npz"
    PrototypeClassifier(build_prototypes(emb, y, 4), CLASS_NAMES).save(good)
    trunc = tmp_path / "trunc.npz"
    trunc.write_bytes(good.read_bytes()[:100])
    with pytest.raises(InputError, match="trunc.npz: not a readable prototype file"):
        PrototypeClassifier.load(trunc)
    with pytest.raises(
        InputError, match=r"good.npz: prototypes have shape \(4, 16\), the encoder embeds to 32"
    ):
        PrototypeClassifier.load(good, expected_dim=32)
    wrong = tmp_path / "wrong.npz"
    np.savez(wrong, prototypes=np.ones((3, 16)), class_names=np.array(CLASS_NAMES))
    with pytest.raises(InputError, match="wrong.npz: prototypes must be C x D with C = 4"):
        PrototypeClassifier.load(wrong)
    nokey = tmp_path / "nokey.npz"
    np.savez(nokey, prototypes=np.ones((4, 16)))
    with pytest.raises(InputError, match="nokey.npz: prototype file lacks"):
        PrototypeClassifier.load(nokey)
