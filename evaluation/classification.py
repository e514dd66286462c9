"""Classification metrics of tracked objects: per-frame and per-track confusion, P/R/F1, macro-F1.

Predictions are paired with ground truth by IoU >= 0.5 (optimal one-to-one per frame); unmatched
predictions are a detection matter and do not enter these numbers.

* Per frame: every matched (GT box, predicted box) pair is one sample, true class = GT class,
  predicted = the track's label in that frame.
* Per track: every predicted track that matched any GT is one sample; its true class is the class of
  the GT identity it overlapped in most frames and its prediction the label it reported last
  (``track_label="last"``, the locked decision) or the most frequent non-unknown label (``"majority"``).

Rows of the confusion matrix are the GT classes, columns the same classes plus ``"unknown"``; a
label outside ``CLASS_NAMES`` counts as ``"unknown"``. Recall of a class therefore counts an
"unknown" answer as a miss; precision only looks at predictions of that class.
"""

from __future__ import annotations

from collections import Counter, defaultdict
from dataclasses import dataclass
from typing import Literal

import numpy as np

from evaluation.matching import boxes_array, match_iou
from evaluation.sequences import Sequence
from perception.types import CLASS_NAMES, UNKNOWN_LABEL

PRED_LABELS: tuple[str, ...] = (*CLASS_NAMES, UNKNOWN_LABEL)


def _norm_label(label: str | None) -> str:
    return label if label in CLASS_NAMES else UNKNOWN_LABEL


def _ratio(num: float, den: float) -> float | None:
    return float(num) / float(den) if den > 0 else None


@dataclass
class ConfusionResult:
    """Confusion matrix over ``CLASS_NAMES`` x ``PRED_LABELS`` and the rates derived from it."""

    matrix: np.ndarray  # (len(CLASS_NAMES), len(PRED_LABELS)) int

    @classmethod
    def empty(cls) -> ConfusionResult:
        return cls(np.zeros((len(CLASS_NAMES), len(PRED_LABELS)), dtype=int))

    def add(self, true: str, pred: str | None) -> None:
        self.matrix[CLASS_NAMES.index(true), PRED_LABELS.index(_norm_label(pred))] += 1

    def merged(self, other: ConfusionResult) -> ConfusionResult:
        return ConfusionResult(self.matrix + other.matrix)

    @property
    def num(self) -> int:
        return int(self.matrix.sum())

    def recall(self, c: str) -> float | None:
        i = CLASS_NAMES.index(c)
        return _ratio(self.matrix[i, i], self.matrix[i].sum())

    def precision(self, c: str) -> float | None:
        i = CLASS_NAMES.index(c)
        return _ratio(self.matrix[i, i], self.matrix[:, i].sum())

    def f1(self, c: str) -> float | None:
        i = CLASS_NAMES.index(c)
        tp = self.matrix[i, i]
        return _ratio(2 * tp, self.matrix[i].sum() + self.matrix[:, i].sum())

    def active_classes(self) -> list[str]:
        """Classes present in the GT or predicted at least once (those macro-F1 averages over)."""
        k = len(CLASS_NAMES)
        return [
            c
            for i, c in enumerate(CLASS_NAMES)
            if self.matrix[i].sum() > 0 or self.matrix[:, i][:k].sum() > 0
        ]

    @property
    def macro_f1(self) -> float | None:
        vals = [self.f1(c) or 0.0 for c in self.active_classes()]
        return float(np.mean(vals)) if vals else None

    @property
    def accuracy(self) -> float | None:
        return _ratio(np.trace(self.matrix[:, : len(CLASS_NAMES)]), self.num)

    @property
    def unknown_rate(self) -> float | None:
        return _ratio(self.matrix[:, -1].sum(), self.num)

    def to_dict(self) -> dict:
        return {
            "num": self.num,
            "rows": list(CLASS_NAMES),
            "cols": list(PRED_LABELS),
            "confusion": self.matrix.tolist(),
            "per_class": {
                c: {
                    "precision": self.precision(c),
                    "recall": self.recall(c),
                    "f1": self.f1(c),
                    "support": int(self.matrix[i].sum()),
                }
                for i, c in enumerate(CLASS_NAMES)
            },
            "macro_f1": self.macro_f1,
            "accuracy": self.accuracy,
            "unknown_rate": self.unknown_rate,
        }


@dataclass
class ClassificationReport:
    """Per-frame and per-track classification results, overall and per sequence."""

    per_frame: ConfusionResult
    per_track: ConfusionResult
    per_sequence: dict[str, tuple[ConfusionResult, ConfusionResult]]  # (per-frame, per-track)
    settings: dict

    def to_dict(self) -> dict:
        return {
            "settings": self.settings,
            "per_frame": self.per_frame.to_dict(),
            "per_track": self.per_track.to_dict(),
            "per_sequence": {
                k: {"per_frame": f.to_dict(), "per_track": t.to_dict()}
                for k, (f, t) in self.per_sequence.items()
            },
        }


def _evaluate_one(
    gt: Sequence, pred: Sequence, iou_threshold: float, track_label: str
) -> tuple[ConfusionResult, ConfusionResult]:
    n = gt.frame_count(pred)
    g_frames, p_frames = gt.by_frame(n), pred.by_frame(n)
    frame_cm = ConfusionResult.empty()
    gt_class_votes: dict[int, Counter] = defaultdict(Counter)
    overlap: dict[int, Counter] = defaultdict(Counter)  # pred track -> GT id -> matched frames
    labels: dict[int, list[tuple[int, str | None]]] = defaultdict(list)  # pred track -> (frame, label)
    for t in range(n):
        g = [b for b in g_frames[t] if b.label in CLASS_NAMES]
        p = p_frames[t]
        for b in g:
            gt_class_votes[b.track_id][b.label] += 1
        for b in p:
            labels[b.track_id].append((t, b.label))
        for gi, pi in match_iou(boxes_array(g), boxes_array(p), iou_threshold):
            frame_cm.add(g[gi].label, p[pi].label)
            overlap[p[pi].track_id][g[gi].track_id] += 1
    track_cm = ConfusionResult.empty()
    for tid, gts in overlap.items():
        gt_id = max(gts.items(), key=lambda kv: (kv[1], -kv[0]))[0]
        true = gt_class_votes[gt_id].most_common(1)[0][0]
        seq_labels = [lab for _, lab in sorted(labels[tid], key=lambda x: x[0])]
        if track_label == "last":
            pred_label = seq_labels[-1]
        else:
            known = Counter(_norm_label(lab) for lab in seq_labels if _norm_label(lab) != UNKNOWN_LABEL)
            pred_label = known.most_common(1)[0][0] if known else UNKNOWN_LABEL
        track_cm.add(true, pred_label)
    return frame_cm, track_cm


def evaluate_classification(
    gt: dict[str, Sequence],
    pred: dict[str, Sequence],
    iou_threshold: float = 0.5,
    track_label: Literal["last", "majority"] = "last",
) -> ClassificationReport:
    """Classification of predicted tracks against GT classes, per frame and per track.

    Args:
        gt: ground truth per sequence name (boxes need class labels from ``CLASS_NAMES``).
        pred: predicted tracks with labels, per sequence name.
        iou_threshold: IoU needed to pair a prediction with a GT box.
        track_label: which of a track's labels is its per-track decision.
    """
    if track_label not in ("last", "majority"):
        raise ValueError(f"track_label must be 'last' or 'majority', got {track_label!r}")
    per_seq = {
        name: _evaluate_one(g, pred.get(name) or Sequence(name, []), iou_threshold, track_label)
        for name, g in gt.items()
    }
    frame_cm, track_cm = ConfusionResult.empty(), ConfusionResult.empty()
    for f, t in per_seq.values():
        frame_cm, track_cm = frame_cm.merged(f), track_cm.merged(t)
    return ClassificationReport(
        per_frame=frame_cm,
        per_track=track_cm,
        per_sequence=per_seq,
        settings={"iou_threshold": iou_threshold, "track_label": track_label},
    )
