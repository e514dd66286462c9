"""Per-frame box matching: IoU and centre-distance similarity with optimal one-to-one assignment."""

from __future__ import annotations

import numpy as np
from scipy.optimize import linear_sum_assignment

from evaluation.sequences import EvalBox

# Cost given to pairs that fail the rule: large enough that the assignment maximises the number of
# valid pairs before it minimises their cost.
_INVALID = 1e6


def boxes_array(boxes: list[EvalBox]) -> np.ndarray:
    """(N, 4) float xyxy array."""
    return np.asarray([b.box for b in boxes], dtype=float).reshape(-1, 4)


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise IoU of xyxy boxes, shape (len(a), len(b))."""
    a = np.asarray(a, dtype=float).reshape(-1, 4)
    b = np.asarray(b, dtype=float).reshape(-1, 4)
    ix1 = np.maximum(a[:, None, 0], b[None, :, 0])
    iy1 = np.maximum(a[:, None, 1], b[None, :, 1])
    ix2 = np.minimum(a[:, None, 2], b[None, :, 2])
    iy2 = np.minimum(a[:, None, 3], b[None, :, 3])
    inter = np.clip(ix2 - ix1, 0, None) * np.clip(iy2 - iy1, 0, None)
    area_a = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    area_b = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    union = area_a[:, None] + area_b[None, :] - inter
    with np.errstate(invalid="ignore", divide="ignore"):
        out = np.where(union > 0, inter / union, 0.0)
    return out


def centre_distance_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise Euclidean distance (px) between box centres, shape (len(a), len(b))."""
    a = np.asarray(a, dtype=float).reshape(-1, 4)
    b = np.asarray(b, dtype=float).reshape(-1, 4)
    ca = np.stack([(a[:, 0] + a[:, 2]) / 2, (a[:, 1] + a[:, 3]) / 2], axis=1)
    cb = np.stack([(b[:, 0] + b[:, 2]) / 2, (b[:, 1] + b[:, 3]) / 2], axis=1)
    return np.linalg.norm(ca[:, None, :] - cb[None, :, :], axis=2)


def match_iou(gt: np.ndarray, pred: np.ndarray, threshold: float = 0.5) -> list[tuple[int, int]]:
    """Optimal one-to-one (gt_index, pred_index) pairs with IoU >= ``threshold``, maximising IoU."""
    if len(gt) == 0 or len(pred) == 0:
        return []
    iou = iou_matrix(gt, pred)
    valid = iou >= threshold - 1e-12
    rows, cols = linear_sum_assignment(np.where(valid, -iou, _INVALID))
    return [(int(r), int(c)) for r, c in zip(rows, cols, strict=True) if valid[r, c]]


def match_centre(gt: np.ndarray, pred: np.ndarray, max_px: float = 3.0) -> list[tuple[int, int]]:
    """Optimal one-to-one pairs whose centres are less than ``max_px`` apart (the thesis's TP rule)."""
    if len(gt) == 0 or len(pred) == 0:
        return []
    dist = centre_distance_matrix(gt, pred)
    valid = dist < max_px
    rows, cols = linear_sum_assignment(np.where(valid, dist, _INVALID))
    return [(int(r), int(c)) for r, c in zip(rows, cols, strict=True) if valid[r, c]]


def greedy_score_match(
    gt: np.ndarray, pred: np.ndarray, scores: np.ndarray, threshold: float = 0.5
) -> np.ndarray:
    """COCO's matching for AP: detections in descending score take the best free GT with IoU >= threshold.

    Returns a bool array over ``pred`` (True = true positive).
    """
    tp = np.zeros(len(pred), dtype=bool)
    if len(gt) == 0 or len(pred) == 0:
        return tp
    iou = iou_matrix(gt, pred)
    taken = np.zeros(len(gt), dtype=bool)
    for p in np.argsort(-np.asarray(scores, dtype=float), kind="mergesort"):
        cand = np.where(taken, -1.0, iou[:, p])
        g = int(np.argmax(cand))
        if cand[g] >= threshold - 1e-12:
            taken[g] = True
            tp[p] = True
    return tp
