"""Per-crop classification metrics (per-class F1, macro F1, recall) for the classifier reports."""

from __future__ import annotations

import numpy as np

from perception.types import CLASS_NAMES


def per_class_f1(y_true: np.ndarray, y_pred: np.ndarray, num_classes: int = len(CLASS_NAMES)) -> dict:
    """F1, precision, recall per class (predictions of -1 = unknown count as misses) and macro F1."""
    y_true, y_pred = np.asarray(y_true), np.asarray(y_pred)
    out: dict = {"per_class": {}}
    f1s = []
    for c in range(num_classes):
        tp = int(np.sum((y_pred == c) & (y_true == c)))
        fp = int(np.sum((y_pred == c) & (y_true != c)))
        fn = int(np.sum((y_pred != c) & (y_true == c)))
        p = tp / (tp + fp) if tp + fp else 0.0
        r = tp / (tp + fn) if tp + fn else 0.0
        f = 2 * p * r / (p + r) if p + r else 0.0
        f1s.append(f)
        name = CLASS_NAMES[c] if num_classes == len(CLASS_NAMES) else str(c)
        out["per_class"][name] = {
            "f1": round(f, 4),
            "precision": round(p, 4),
            "recall": round(r, 4),
            "n": tp + fn,
        }
    out["macro_f1"] = round(float(np.mean(f1s)), 4)
    out["accuracy"] = round(float(np.mean(y_true == y_pred)), 4) if len(y_true) else 0.0
    out["unknown_rate"] = round(float(np.mean(y_pred == -1)), 4) if len(y_true) else 0.0
    return out
