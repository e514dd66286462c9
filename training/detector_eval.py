"""Quick detection metrics: greedy IoU matching by score, P/R/F1 at a threshold, AP50 (all-point)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np


def iou_matrix(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Pairwise IoU of xyxy boxes, (len(a), len(b))."""
    if len(a) == 0 or len(b) == 0:
        return np.zeros((len(a), len(b)), np.float32)
    x1 = np.maximum(a[:, None, 0], b[None, :, 0])
    y1 = np.maximum(a[:, None, 1], b[None, :, 1])
    x2 = np.minimum(a[:, None, 2], b[None, :, 2])
    y2 = np.minimum(a[:, None, 3], b[None, :, 3])
    inter = np.clip(x2 - x1, 0, None) * np.clip(y2 - y1, 0, None)
    aa = (a[:, 2] - a[:, 0]) * (a[:, 3] - a[:, 1])
    ab = (b[:, 2] - b[:, 0]) * (b[:, 3] - b[:, 1])
    return inter / np.maximum(aa[:, None] + ab[None, :] - inter, 1e-9)


def match_frame(pred: np.ndarray, scores: np.ndarray, gt: np.ndarray, iou_thr: float = 0.5) -> np.ndarray:
    """Greedy matching by descending score; returns each prediction's matched IoU (0: false positive)."""
    out = np.zeros(len(pred), np.float32)
    if len(pred) == 0 or len(gt) == 0:
        return out
    ious = iou_matrix(pred, gt)
    used = np.zeros(len(gt), bool)
    for i in np.argsort(-scores):
        cand = np.where(~used, ious[i], -1.0)
        j = int(np.argmax(cand))
        if cand[j] >= iou_thr:
            used[j] = True
            out[i] = cand[j]
    return out


@dataclass
class DetectionStats:
    """Accumulates per-prediction (score, matched IoU) and the ground-truth count over frames."""

    scores: list[np.ndarray] = field(default_factory=list)
    ious: list[np.ndarray] = field(default_factory=list)
    n_gt: int = 0
    n_frames: int = 0

    def add(self, pred: np.ndarray, scores: np.ndarray, gt: np.ndarray, iou_thr: float = 0.5) -> None:
        self.scores.append(np.asarray(scores, np.float32))
        self.ious.append(match_frame(np.asarray(pred).reshape(-1, 4), np.asarray(scores), gt, iou_thr))
        self.n_gt += len(gt)
        self.n_frames += 1

    def merged(self, other: DetectionStats) -> DetectionStats:
        return DetectionStats(
            self.scores + other.scores,
            self.ious + other.ious,
            self.n_gt + other.n_gt,
            self.n_frames + other.n_frames,
        )

    def _sorted(self) -> tuple[np.ndarray, np.ndarray]:
        s = np.concatenate(self.scores) if self.scores else np.zeros(0, np.float32)
        m = np.concatenate(self.ious) if self.ious else np.zeros(0, np.float32)
        order = np.argsort(-s, kind="stable")
        return s[order], m[order]

    def at(self, threshold: float) -> dict[str, float]:
        """Precision, recall, F1 and mean matched IoU of predictions with score >= threshold."""
        s, m = self._sorted()
        keep = s >= threshold
        tp = int((m[keep] > 0).sum())
        fp = int(keep.sum()) - tp
        p = tp / max(tp + fp, 1)
        r = tp / max(self.n_gt, 1)
        f1 = 2 * p * r / max(p + r, 1e-9)
        miou = float(m[keep][m[keep] > 0].mean()) if tp else 0.0
        return {
            "threshold": threshold,
            "P": p,
            "R": r,
            "F1": f1,
            "TP": tp,
            "FP": fp,
            "n_gt": self.n_gt,
            "mIoU": miou,
        }

    def best_f1(self) -> dict[str, float]:
        """The operating point (score threshold) with the highest F1."""
        s, m = self._sorted()
        if s.size == 0:
            return self.at(1.0)
        tp = np.cumsum(m > 0)
        fp = np.cumsum(m <= 0)
        p = tp / np.maximum(tp + fp, 1)
        r = tp / max(self.n_gt, 1)
        f1 = 2 * p * r / np.maximum(p + r, 1e-9)
        i = int(np.argmax(f1))
        return self.at(float(s[i]))

    def ap50(self) -> float:
        """All-point interpolated average precision at the matching IoU used in :meth:`add`."""
        s, m = self._sorted()
        if self.n_gt == 0 or s.size == 0:
            return 0.0
        tp = np.cumsum(m > 0)
        fp = np.cumsum(m <= 0)
        rec = tp / self.n_gt
        prec = tp / np.maximum(tp + fp, 1)
        mrec = np.concatenate([[0.0], rec, [rec[-1]]])
        mpre = np.concatenate([[1.0], prec, [0.0]])
        mpre = np.maximum.accumulate(mpre[::-1])[::-1]
        idx = np.where(mrec[1:] != mrec[:-1])[0]
        return float(np.sum((mrec[idx + 1] - mrec[idx]) * mpre[idx + 1]))
