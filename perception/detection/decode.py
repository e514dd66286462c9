"""Decode the centre-heatmap detector's outputs into boxes (numpy only, shared by runtime and evaluation)."""

from __future__ import annotations

import cv2
import numpy as np

OUT_STRIDE = 4


def scale_boxes(boxes: np.ndarray, k: float, pad: float = 0.0) -> np.ndarray:
    """Grow (or shrink) xyxy boxes by ``k`` about their centres, then add ``pad`` pixels on every side."""
    c = (boxes[:, :2] + boxes[:, 2:]) / 2
    half = (boxes[:, 2:] - boxes[:, :2]) / 2 * k + pad
    return np.concatenate([c - half, c + half], axis=1)


def nms(boxes: np.ndarray, scores: np.ndarray, iou: float) -> np.ndarray:
    """Indices kept by greedy IoU non-maximum suppression, highest score first."""
    order = np.argsort(-scores)
    keep: list[int] = []
    areas = np.clip(boxes[:, 2] - boxes[:, 0], 0, None) * np.clip(boxes[:, 3] - boxes[:, 1], 0, None)
    while order.size:
        i = int(order[0])
        keep.append(i)
        rest = order[1:]
        xx1 = np.maximum(boxes[i, 0], boxes[rest, 0])
        yy1 = np.maximum(boxes[i, 1], boxes[rest, 1])
        xx2 = np.minimum(boxes[i, 2], boxes[rest, 2])
        yy2 = np.minimum(boxes[i, 3], boxes[rest, 3])
        inter = np.clip(xx2 - xx1, 0, None) * np.clip(yy2 - yy1, 0, None)
        ious = inter / np.maximum(areas[i] + areas[rest] - inter, 1e-9)
        order = rest[ious <= iou]
    return np.asarray(keep, dtype=np.int64)


def decode(
    heat: np.ndarray,
    ltrb: np.ndarray,
    cls: np.ndarray | None,
    score_threshold: float = 0.1,
    max_dets: int = 100,
    nms_iou: float = 0.5,
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
    """Peaks of one image's heatmap -> boxes in model-input pixels.

    Args:
        heat: (h, w) or (1, h, w) heatmap in [0, 1].
        ltrb: (4, h, w) distances from each cell centre to the box sides, input pixels.
        cls: (C, h, w) class probabilities, or None.
        score_threshold: lowest peak score kept.
        max_dets: most boxes returned.
        nms_iou: IoU above which a lower-scored box is suppressed (large targets can make two peaks).

    Returns:
        boxes (K, 4) xyxy float32, scores (K,), class probabilities (K, C) or None.
    """
    heat = np.asarray(heat, np.float32).reshape(heat.shape[-2:])
    peak = cv2.dilate(heat, np.ones((3, 3), np.uint8))
    ys, xs = np.nonzero((heat >= peak) & (heat >= score_threshold))
    scores = heat[ys, xs]
    if scores.size > 4 * max_dets:
        top = np.argpartition(-scores, 4 * max_dets)[: 4 * max_dets]
        ys, xs, scores = ys[top], xs[top], scores[top]
    cx = (xs.astype(np.float32) + 0.5) * OUT_STRIDE
    cy = (ys.astype(np.float32) + 0.5) * OUT_STRIDE
    d = ltrb[:, ys, xs]
    boxes = np.stack([cx - d[0], cy - d[1], cx + d[2], cy + d[3]], axis=1).astype(np.float32)
    probs = None if cls is None else np.asarray(cls[:, ys, xs].T, np.float32)
    use_nms = boxes.shape[0] > 1 and nms_iou < 1.0
    keep = nms(boxes, scores, nms_iou) if use_nms else np.argsort(-scores)
    keep = keep[:max_dets]
    return boxes[keep], scores[keep].astype(np.float32), None if probs is None else probs[keep]
