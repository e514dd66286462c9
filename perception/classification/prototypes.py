"""Nearest-prototype classification by cosine similarity with an open-set "unknown" label.

Prototype files (``.npz``) hold ``prototypes`` (M x D, L2-normalised means of training embeddings),
``class_names`` (C strings), ``unknown_threshold`` (cosine below which the crop is "unknown",
calibrated on validation) and ``temperature`` (softmax temperature for confidences). A class may
have several prototypes (real footage and simulator renders look different): ``prototype_class``
(M ints) then says whose each row is, and a class's similarity is that of its nearest prototype.
Without it there is one prototype per class, in class order.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from common.errors import InputError
from perception.classification.encoder import l2_normalize
from perception.types import UNKNOWN_LABEL


@dataclass(frozen=True)
class ClassScores:
    """Classification of one crop.

    ``scores`` are softmax probabilities over the classes (sum to 1); ``similarity`` is the cosine
    to the best prototype. ``label`` is ``"unknown"`` when that cosine is below the threshold.
    """

    label: str
    confidence: float
    scores: dict[str, float] = field(default_factory=dict)
    similarity: float = 0.0


class PrototypeClassifier:
    """Cosine nearest-prototype classifier."""

    def __init__(
        self,
        prototypes: np.ndarray,
        class_names: Sequence[str],
        unknown_threshold: float = -1.0,
        temperature: float = 0.05,
        prototype_class: Sequence[int] | np.ndarray | None = None,
    ) -> None:
        p = np.asarray(prototypes, np.float32)
        n = len(class_names)
        owner = np.arange(n) if prototype_class is None else np.asarray(prototype_class, np.int64).ravel()
        if p.ndim != 2 or p.shape[0] != len(owner) or p.shape[0] == 0 or n == 0:
            rows = f"C = {n} classes" if prototype_class is None else f"M = {len(owner)} owned rows"
            raise ValueError(f"prototypes must be C x D with {rows}, got {p.shape}")
        if owner.min() < 0 or owner.max() >= n or len(np.unique(owner)) != n:
            raise ValueError(f"prototype_class must name each of the {n} classes at least once")
        if not np.all(np.isfinite(p)):
            raise ValueError("prototypes contain non-finite values")
        if temperature <= 0:
            raise ValueError(f"temperature must be > 0, got {temperature}")
        self.prototypes = l2_normalize(p)
        self.prototype_class = owner
        self._single = prototype_class is None or np.array_equal(owner, np.arange(n))
        self.class_names = tuple(str(c) for c in class_names)
        self.unknown_threshold = float(unknown_threshold)
        self.temperature = float(temperature)

    @property
    def dim(self) -> int:
        return int(self.prototypes.shape[1])

    def similarities(self, emb: np.ndarray) -> np.ndarray:
        """Cosine similarity N x C to each class's nearest prototype (embeddings are re-normalised)."""
        emb = np.atleast_2d(np.asarray(emb, np.float32))
        if emb.shape[1] != self.dim:
            raise ValueError(f"embedding dim {emb.shape[1]} does not match prototypes ({self.dim})")
        sims = l2_normalize(emb) @ self.prototypes.T
        if self._single:
            return sims
        out = np.full((len(sims), len(self.class_names)), -np.inf, np.float32)
        for c in range(len(self.class_names)):
            out[:, c] = sims[:, self.prototype_class == c].max(axis=1)
        return out

    def classify(self, emb: np.ndarray) -> list[ClassScores]:
        """One :class:`ClassScores` per embedding row."""
        sims = self.similarities(emb)
        logits = sims / self.temperature
        logits -= logits.max(axis=1, keepdims=True)
        probs = np.exp(logits)
        probs /= probs.sum(axis=1, keepdims=True)
        out = []
        for s, p in zip(sims, probs, strict=True):
            k = int(np.argmax(s))
            label = self.class_names[k] if s[k] >= self.unknown_threshold else UNKNOWN_LABEL
            scores = {c: float(v) for c, v in zip(self.class_names, p, strict=True)}
            out.append(ClassScores(label, float(p[k]), scores, float(s[k])))
        return out

    def predict_indices(self, emb: np.ndarray) -> np.ndarray:
        """Index of the nearest prototype per row, -1 for unknown."""
        sims = self.similarities(emb)
        k = sims.argmax(axis=1)
        return np.where(sims.max(axis=1) >= self.unknown_threshold, k, -1)

    def save(self, path: str | Path, **meta: object) -> None:
        """Write the prototype file (extra ``meta`` values are stored alongside)."""
        np.savez(
            path,
            prototypes=self.prototypes,
            class_names=np.array(self.class_names),
            unknown_threshold=np.float32(self.unknown_threshold),
            temperature=np.float32(self.temperature),
            prototype_class=self.prototype_class,
            **{k: np.asarray(v) for k, v in meta.items()},
        )

    @classmethod
    def load(
        cls, path: str | Path, unknown_threshold: float | None = None, expected_dim: int | None = None
    ) -> PrototypeClassifier:
        """Read a prototype file; errors name the file.

        Args:
            path: ``.npz`` written by :meth:`save`.
            unknown_threshold: override the stored (calibrated) threshold.
            expected_dim: the encoder's embedding size; a mismatch is an error.
        """
        path = Path(path)
        if not path.is_file():
            raise InputError(f"{path}: prototype file not found")
        try:
            with np.load(path, allow_pickle=False) as z:
                protos = np.array(z["prototypes"])
                names = [str(c) for c in z["class_names"]]
                thr = float(z["unknown_threshold"]) if "unknown_threshold" in z else -1.0
                temp = float(z["temperature"]) if "temperature" in z else 0.05
                owner = np.array(z["prototype_class"]) if "prototype_class" in z else None
        except KeyError as exc:
            raise InputError(f"{path}: prototype file lacks {exc}") from None
        except Exception as exc:  # zipfile/pickle errors for truncated or foreign files
            raise InputError(f"{path}: not a readable prototype file ({type(exc).__name__}: {exc})") from None
        if expected_dim is not None and (protos.ndim != 2 or protos.shape[1] != expected_dim):
            raise InputError(
                f"{path}: prototypes have shape {protos.shape}, the encoder embeds to {expected_dim}"
            )
        try:
            return cls(protos, names, thr if unknown_threshold is None else unknown_threshold, temp, owner)
        except ValueError as exc:
            raise InputError(f"{path}: {exc}") from None


def build_prototypes(emb: np.ndarray, labels: np.ndarray, num_classes: int) -> np.ndarray:
    """Prototype per class: mean of L2-normalised embeddings, re-normalised (C x D)."""
    emb = l2_normalize(emb)
    protos = np.zeros((num_classes, emb.shape[1]), np.float32)
    for c in range(num_classes):
        sel = emb[labels == c]
        if len(sel) == 0:
            raise ValueError(f"no training embeddings for class {c}")
        protos[c] = sel.mean(axis=0)
    return l2_normalize(protos)
