"""Tighten the boxes of small detections to the object's visible extent by local contrast.

The detector's boxes have a floor of about 10-13 px: it learned them from the real dataset, whose
labels carry a margin around small objects. On a camera whose targets are a few pixels (far drones,
birds) that floor alone puts IoU with the true extent below 0.5 (a 4 px drone in a 13 px box has IoU
~0.1), which is what cost the thesis most of its AP50/HOTA. A small airborne object is a compact blob
that differs from the sky/ground around it, so its extent can be read from the image: estimate the
background from the ring of a window twice the box size (per row where the scene changes with height),
threshold the contrast at a fraction of the peak inside the box, and take the bounding box of the
connected blob holding the peak.

The refined box is used only when the evidence is clear: the peak stands out of the ring's noise, the
blob does not touch the window edge (that is clutter or a larger object) and is not much larger than
the model's box. Otherwise the model's box stays.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np


def _grey(image: np.ndarray) -> np.ndarray:
    if image.ndim == 2:
        return image
    if image.shape[2] == 1:
        return image[:, :, 0]
    return cv2.cvtColor(image, cv2.COLOR_BGR2GRAY)


@dataclass(frozen=True)
class RefineParams:
    """How ``refine_box`` reads a blob's extent (one set per camera kind: optics blur differently).

    ``max_growth``: the model's box bounds the blob only loosely. Its extent is a regression of the
    object's size, a pixel or two short as often as long, so a blob up to this factor larger than the
    model's box is still the object; beyond that it is clutter the threshold let in.
    ``retry_window``: a second try with the window cut to this fraction of the box size when the first
    fails (a window reaching a treeline or the horizon makes the ring's background wrong); 0: none.
    ``thin_px`` / ``thin_frac``: a blob at most ``thin_px`` thick along an axis loses the border rows
    (columns) whose summed contrast is under ``thin_frac`` of the strongest one: anti-aliasing and blur
    spread a 2-3 px object over a row more on each side at half its contrast; 0: no trim.
    """

    max_size_px: float = 24.0
    threshold_frac: float = 0.5
    min_snr: float = 4.0
    max_growth: float = 1.0
    retry_window: float = 0.0
    thin_px: int = 0
    thin_frac: float = 0.5
    min_score: float = 0.25


def refine_box(grey: np.ndarray, box: np.ndarray, params: RefineParams | None = None) -> np.ndarray:
    """The tight box of the blob inside ``box`` (x1, y1, x2, y2 in ``grey``'s pixels), or ``box``.

    Args:
        grey: single-channel frame.
        box: the detector's box.
        params: see ``RefineParams`` (None: its defaults).
    """
    p = params or RefineParams()
    x0, y0, x1, y1 = (float(v) for v in box)
    w, h = x1 - x0, y1 - y0
    if not (0.0 < max(w, h) <= p.max_size_px):
        return box
    out = _blob_box(grey, box, p, max(w, h, 8.0))  # half-window = box size: the ring lies outside
    if out is None and p.retry_window > 0:
        out = _blob_box(grey, box, p, max(p.retry_window * max(w, h), 6.0))
    return box if out is None else out


def _blob_box(grey: np.ndarray, box: np.ndarray, p: RefineParams, r: float) -> np.ndarray | None:
    """The blob's box read in a window of half-size ``r`` about the box centre, or None."""
    x0, y0, x1, y1 = (float(v) for v in box)
    w, h = x1 - x0, y1 - y0
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    hh, ww = grey.shape[:2]
    a0, b0 = max(0, int(np.floor(cx - r))), max(0, int(np.floor(cy - r)))
    a1, b1 = min(ww, int(np.ceil(cx + r))), min(hh, int(np.ceil(cy + r)))
    win = grey[b0:b1, a0:a1].astype(np.float32)
    if win.shape[0] < 5 or win.shape[1] < 5:
        return None
    contrast, sigma = _contrast(win)
    ix0, iy0 = max(0, int(np.floor(x0)) - a0), max(0, int(np.floor(y0)) - b0)
    ix1, iy1 = min(win.shape[1], int(np.ceil(x1)) - a0), min(win.shape[0], int(np.ceil(y1)) - b0)
    inner = contrast[iy0:iy1, ix0:ix1]
    if inner.size == 0:
        return None
    k = int(np.argmax(inner))
    peak = float(inner.flat[k])
    if peak < p.min_snr * sigma:
        return None
    py, px = divmod(k, inner.shape[1])
    mask = (contrast >= max(p.threshold_frac * peak, 2.5 * sigma)).astype(np.uint8)
    _, labels, stats, _ = cv2.connectedComponentsWithStats(mask, connectivity=8)
    lab = labels[py + iy0, px + ix0]
    sx, sy, sw, sh, _ = (int(v) for v in stats[lab])
    touches_edge = sx == 0 or sy == 0 or sx + sw == win.shape[1] or sy + sh == win.shape[0]
    if lab == 0 or touches_edge or sw > p.max_growth * w or sh > p.max_growth * h:
        return None
    if p.thin_px:
        blob = contrast[sy : sy + sh, sx : sx + sw] * (labels[sy : sy + sh, sx : sx + sw] == lab)
        if 3 <= sh <= p.thin_px:
            sy, sh = _trim(blob.sum(axis=1), p.thin_frac, sy)
        if 3 <= sw <= p.thin_px:
            sx, sw = _trim(blob.sum(axis=0), p.thin_frac, sx)
    return np.array([a0 + sx, b0 + sy, a0 + sx + sw, b0 + sy + sh], dtype=box.dtype)


def _contrast(win: np.ndarray) -> tuple[np.ndarray, float]:
    """|window - background| and the background's noise (a robust standard deviation).

    The background is the ring's median, or, where it fits the ring better, a value per row from the
    window's two outermost columns on each side: near the horizon or a treeline the background
    changes from row to row, and one level for the whole ring puts half of it far off (its spread
    then swamps the object's peak).
    """
    ring = np.concatenate([win[0], win[-1], win[1:-1, 0], win[1:-1, -1]])
    bg = float(np.median(ring))
    sigma = 1.4826 * float(np.median(np.abs(ring - bg))) + 1.0  # +1: 8-bit quantisation floor
    sides = np.concatenate([win[:, :2], win[:, -2:]], axis=1)
    per_row = np.median(sides, axis=1)
    padded = np.pad(per_row, 1, mode="edge")  # a 3-row median: one noisy row does not make an edge
    per_row = np.median(np.stack([padded[:-2], padded[1:-1], padded[2:]]), axis=0)
    row_sigma = 1.4826 * float(np.median(np.abs(sides - per_row[:, None]))) + 1.0
    if row_sigma < sigma:
        return np.abs(win - per_row[:, None]), row_sigma
    return np.abs(win - bg), sigma


def _trim(profile: np.ndarray, frac: float, start: int) -> tuple[int, int]:
    """(start, length) of the span of ``profile`` entries at least ``frac`` of its maximum."""
    keep = np.flatnonzero(profile >= frac * profile.max())
    return start + int(keep[0]), int(keep[-1] + 1 - keep[0])


def refine_boxes(
    image: np.ndarray, boxes: np.ndarray, scores: np.ndarray, params: RefineParams
) -> np.ndarray:
    """``refine_box`` on every box with score >= ``params.min_score`` and longer side <=
    ``params.max_size_px``.

    Args:
        image: the frame (BGR or grey) the boxes are in.
        boxes: N x 4 (x1, y1, x2, y2) frame pixels; not modified.
        scores: N detection scores (lower-scored boxes are many and rarely decide a match).
        params: see ``RefineParams``.

    Returns:
        A new N x 4 array.
    """
    out = boxes.copy()
    if len(boxes) == 0:
        return out
    side = np.maximum(boxes[:, 2] - boxes[:, 0], boxes[:, 3] - boxes[:, 1])
    todo = np.flatnonzero((scores >= params.min_score) & (side <= params.max_size_px))
    if len(todo) == 0:
        return out
    grey = _grey(image)
    for i in todo:
        out[i] = refine_box(grey, boxes[i], params)
    return out
