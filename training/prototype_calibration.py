"""The prototype classifier's calibration: open-set threshold and softmax temperature (numpy only, so
evaluation tools can use it without torch)."""

from __future__ import annotations

import numpy as np


def calibrate(
    protos: np.ndarray, val_emb: np.ndarray, val_y: np.ndarray, percentile: float = 2.0
) -> tuple[float, float]:
    """Unknown threshold (``percentile`` of the best cosine on validation) and softmax temperature (NLL)."""
    sims = val_emb @ protos.T
    threshold = float(np.percentile(sims.max(axis=1), percentile))
    return threshold, fit_temperature(sims, val_y, np.geomspace(0.005, 0.5, 60), default=0.05)


def fit_temperature(sims: np.ndarray, labels: np.ndarray, grid, default: float) -> float:
    """The softmax temperature of ``grid`` with the least NLL of ``labels`` given the class
    similarities ``sims`` (crops x classes); ``default`` when none has a finite NLL."""
    best_t, best_nll = default, float("inf")
    for t in grid:
        logits = sims / t
        logits = logits - logits.max(axis=1, keepdims=True)
        logp = logits - np.log(np.exp(logits).sum(axis=1, keepdims=True))
        nll = float(-logp[np.arange(len(labels)), labels].mean())
        if nll < best_nll:
            best_t, best_nll = float(t), nll
    return best_t
