"""Detection metrics: precision / recall / F1 under two TP rules, and COCO-style AP50.

* IoU rule: a prediction is a TP when it is matched one-to-one to a GT box with IoU >= 0.5.
* Centre rule (the thesis's): a TP when predicted and GT box centres are less than 3 px apart.
* AP50: COCO convention (greedy matching in score order, IoU >= 0.5, 101-point interpolated
  precision over recall 0, 0.01, ..., 1).

Matching is class-agnostic (the detector's job is "is there an object"); per-class and per-distance
breakdowns report the recall of the GT in that group. When predictions carry class labels, a
class-aware evaluation per class is added (predictions labelled c against GT of class c).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from evaluation.matching import boxes_array, greedy_score_match, match_centre, match_iou
from evaluation.sequences import EvalBox, Sequence
from perception.types import CLASS_NAMES

RECALL_POINTS = np.linspace(0.0, 1.0, 101)


def _ratio(num: float, den: float) -> float | None:
    return float(num) / float(den) if den > 0 else None


@dataclass
class PRF:
    """TP/FP/FN counts of one matching rule and the rates derived from them (None when undefined)."""

    tp: int = 0
    fp: int = 0
    fn: int = 0

    @property
    def precision(self) -> float | None:
        return _ratio(self.tp, self.tp + self.fp)

    @property
    def recall(self) -> float | None:
        return _ratio(self.tp, self.tp + self.fn)

    @property
    def f1(self) -> float | None:
        return _ratio(2 * self.tp, 2 * self.tp + self.fp + self.fn)

    def add(self, other: PRF) -> None:
        self.tp += other.tp
        self.fp += other.fp
        self.fn += other.fn

    def to_dict(self) -> dict:
        return {
            "tp": self.tp,
            "fp": self.fp,
            "fn": self.fn,
            "precision": self.precision,
            "recall": self.recall,
            "f1": self.f1,
        }


@dataclass
class GroupRecall:
    """Recall of the GT boxes of one group (class or distance bin) under both rules."""

    num_gt: int = 0
    tp_iou: int = 0
    tp_centre: int = 0

    @property
    def recall_iou(self) -> float | None:
        return _ratio(self.tp_iou, self.num_gt)

    @property
    def recall_centre(self) -> float | None:
        return _ratio(self.tp_centre, self.num_gt)

    def to_dict(self) -> dict:
        return {
            "num_gt": self.num_gt,
            "tp_iou": self.tp_iou,
            "tp_centre": self.tp_centre,
            "recall_iou": self.recall_iou,
            "recall_centre": self.recall_centre,
        }


@dataclass
class DetectionMetrics:
    """Detection numbers of one sequence, one class or everything pooled."""

    num_gt: int
    num_pred: int
    iou: PRF
    centre: PRF
    ap50: float | None  # None when there is no GT
    pr_recall: list[float] = field(default_factory=list)  # the 101 recall points
    pr_precision: list[float] = field(default_factory=list)  # interpolated precision at each

    def to_dict(self) -> dict:
        return {
            "num_gt": self.num_gt,
            "num_pred": self.num_pred,
            "iou": self.iou.to_dict(),
            "centre": self.centre.to_dict(),
            "ap50": self.ap50,
            "pr_curve": {"recall": self.pr_recall, "precision": self.pr_precision},
        }


@dataclass
class DetectionReport:
    """Everything :func:`evaluate_detection` measures."""

    per_sequence: dict[str, DetectionMetrics]
    overall: DetectionMetrics
    recall_by_class: dict[str, GroupRecall]
    recall_by_distance: dict[str, GroupRecall]
    per_class: dict[str, DetectionMetrics]  # class-aware; empty when predictions have no labels
    settings: dict

    def to_dict(self) -> dict:
        return {
            "settings": self.settings,
            "overall": self.overall.to_dict(),
            "per_sequence": {k: v.to_dict() for k, v in self.per_sequence.items()},
            "recall_by_class": {k: v.to_dict() for k, v in self.recall_by_class.items()},
            "recall_by_distance": {k: v.to_dict() for k, v in self.recall_by_distance.items()},
            "per_class": {k: v.to_dict() for k, v in self.per_class.items()},
        }


def average_precision(scores: np.ndarray, is_tp: np.ndarray, num_gt: int) -> tuple[float | None, np.ndarray]:
    """COCO 101-point interpolated AP from pooled detections.

    Args:
        scores: confidence of every detection (all frames pooled).
        is_tp: whether each detection was matched (see :func:`greedy_score_match`).
        num_gt: number of GT boxes.

    Returns:
        (AP, precision at each of the 101 recall points); AP is None when ``num_gt`` is 0.
    """
    q = np.zeros(len(RECALL_POINTS))
    if num_gt == 0:
        return None, q
    if len(scores) == 0:
        return 0.0, q
    order = np.argsort(-np.asarray(scores, dtype=float), kind="mergesort")
    tp = np.asarray(is_tp, dtype=float)[order]
    tp_cum = np.cumsum(tp)
    fp_cum = np.cumsum(1.0 - tp)
    rc = tp_cum / num_gt
    pr = tp_cum / np.maximum(tp_cum + fp_cum, np.finfo(float).eps)
    pr = np.maximum.accumulate(pr[::-1])[::-1]  # precision envelope, as COCO
    idx = np.searchsorted(rc, RECALL_POINTS, side="left")
    ok = idx < len(pr)
    q[ok] = pr[idx[ok]]
    return float(q.mean()), q


def distance_bin(box: EvalBox, seq: Sequence, edges_m: tuple[float, ...]) -> str:
    """Distance bin of a GT box: from its ``distance_m`` when known, else the sequence's ``distance_bin``."""
    if box.distance_m is not None:
        d = box.distance_m
        for k, e in enumerate(edges_m):
            if d < e:
                return f"<{e:g}m" if k == 0 else f"{edges_m[k - 1]:g}-{e:g}m"
        return f">={edges_m[-1]:g}m"
    bin_ = seq.meta.get("distance_bin")
    return str(bin_).upper() if bin_ else "unknown"


def _bin_order(label: str, edges_m: tuple[float, ...]) -> tuple[int, str]:
    """Metric bins near to far, then the real clips' CLOSE/MEDIUM/DISTANT, then anything else."""
    probe = [*(e - 1e-6 for e in edges_m), edges_m[-1] + 1e-6]
    metric = [
        distance_bin(EvalBox(0, 0, (0, 0, 0, 0), distance_m=d), Sequence("", []), edges_m) for d in probe
    ]
    named = ["CLOSE", "MEDIUM", "DISTANT"]
    if label in metric:
        return metric.index(label), label
    if label in named:
        return len(metric) + named.index(label), label
    return 99, label


@dataclass
class _SeqMatch:
    """Per-sequence intermediate matching results (reused for pooling)."""

    metrics: DetectionMetrics
    scores: np.ndarray
    is_tp: np.ndarray


def _evaluate_one(
    gt: Sequence,
    pred: Sequence,
    iou_thr: float,
    centre_px: float,
    min_score: float,
    by_class: dict[str, GroupRecall] | None,
    by_dist: dict[str, GroupRecall] | None,
    edges_m: tuple[float, ...],
) -> _SeqMatch:
    n = gt.frame_count(pred)
    g_frames, p_frames = gt.by_frame(n), pred.by_frame(n)
    iou_c, cen_c = PRF(), PRF()
    all_scores, all_tp = [], []
    num_pred = 0
    for g_boxes, p_all in zip(g_frames, p_frames, strict=True):
        g_arr = boxes_array(g_boxes)
        scores = np.asarray([b.score for b in p_all], dtype=float)
        all_scores.append(scores)
        all_tp.append(greedy_score_match(g_arr, boxes_array(p_all), scores, iou_thr))
        p_boxes = [b for b in p_all if b.score >= min_score]
        num_pred += len(p_boxes)
        p_arr = boxes_array(p_boxes)
        m_iou = match_iou(g_arr, p_arr, iou_thr)
        m_cen = match_centre(g_arr, p_arr, centre_px)
        iou_c.add(PRF(len(m_iou), len(p_boxes) - len(m_iou), len(g_boxes) - len(m_iou)))
        cen_c.add(PRF(len(m_cen), len(p_boxes) - len(m_cen), len(g_boxes) - len(m_cen)))
        if by_class is None or by_dist is None:
            continue
        hit_iou = {g for g, _ in m_iou}
        hit_cen = {g for g, _ in m_cen}
        for gi, b in enumerate(g_boxes):
            for group in (
                by_class.setdefault(b.label or "unknown", GroupRecall()),
                by_dist.setdefault(distance_bin(b, gt, edges_m), GroupRecall()),
            ):
                group.num_gt += 1
                group.tp_iou += gi in hit_iou
                group.tp_centre += gi in hit_cen
    scores = np.concatenate(all_scores) if all_scores else np.zeros(0)
    is_tp = np.concatenate(all_tp) if all_tp else np.zeros(0, dtype=bool)
    num_gt = sum(len(f) for f in g_frames)
    ap, q = average_precision(scores, is_tp, num_gt)
    metrics = DetectionMetrics(
        num_gt=num_gt,
        num_pred=num_pred,
        iou=iou_c,
        centre=cen_c,
        ap50=ap,
        pr_recall=[round(float(r), 2) for r in RECALL_POINTS],
        pr_precision=[float(v) for v in q],
    )
    return _SeqMatch(metrics, scores, is_tp)


def _pooled(parts: list[_SeqMatch]) -> DetectionMetrics:
    iou_c, cen_c = PRF(), PRF()
    for p in parts:
        iou_c.add(p.metrics.iou)
        cen_c.add(p.metrics.centre)
    num_gt = sum(p.metrics.num_gt for p in parts)
    scores = np.concatenate([p.scores for p in parts]) if parts else np.zeros(0)
    is_tp = np.concatenate([p.is_tp for p in parts]) if parts else np.zeros(0, dtype=bool)
    ap, q = average_precision(scores, is_tp, num_gt)
    return DetectionMetrics(
        num_gt=num_gt,
        num_pred=sum(p.metrics.num_pred for p in parts),
        iou=iou_c,
        centre=cen_c,
        ap50=ap,
        pr_recall=[round(float(r), 2) for r in RECALL_POINTS],
        pr_precision=[float(v) for v in q],
    )


def _only_label(seq: Sequence, label: str) -> Sequence:
    return Sequence(
        name=seq.name,
        boxes=[b for b in seq.boxes if b.label == label],
        num_frames=seq.num_frames,
        meta=seq.meta,
        source=seq.source,
    )


def evaluate_detection(
    gt: dict[str, Sequence],
    pred: dict[str, Sequence],
    iou_threshold: float = 0.5,
    centre_px: float = 3.0,
    min_score: float = 0.0,
    distance_edges_m: tuple[float, ...] = (25.0, 50.0, 100.0),
) -> DetectionReport:
    """Score detections of every sequence in ``gt`` against the same-named sequence in ``pred``.

    Args:
        gt: ground truth per sequence name.
        pred: predictions per sequence name (a missing name counts as no predictions).
        iou_threshold: IoU for the IoU rule and AP.
        centre_px: centre-distance threshold (strictly less than) of the thesis's rule.
        min_score: predictions below this score are ignored for P/R/F1 (AP always uses all).
        distance_edges_m: bin edges for per-distance recall when boxes carry ``distance_m``.
    """
    by_class: dict[str, GroupRecall] = {}
    by_dist: dict[str, GroupRecall] = {}
    parts: dict[str, _SeqMatch] = {}
    for name, g in gt.items():
        p = pred.get(name) or Sequence(name=name, boxes=[])
        parts[name] = _evaluate_one(
            g, p, iou_threshold, centre_px, min_score, by_class, by_dist, distance_edges_m
        )
    per_class: dict[str, DetectionMetrics] = {}
    if any(p.has_labels() for p in pred.values()):
        labels = sorted(
            {b.label for s in gt.values() for b in s.boxes if b.label},
            key=lambda c: (CLASS_NAMES.index(c) if c in CLASS_NAMES else 99, c),
        )
        for c in labels:
            cls_parts = [
                _evaluate_one(
                    _only_label(g, c),
                    _only_label(pred.get(n) or Sequence(n, []), c),
                    iou_threshold,
                    centre_px,
                    min_score,
                    None,
                    None,
                    distance_edges_m,
                )
                for n, g in gt.items()
            ]
            per_class[c] = _pooled(cls_parts)
    order = {c: i for i, c in enumerate(CLASS_NAMES)}
    return DetectionReport(
        per_sequence={k: v.metrics for k, v in parts.items()},
        overall=_pooled(list(parts.values())),
        recall_by_class=dict(sorted(by_class.items(), key=lambda kv: (order.get(kv[0], 99), kv[0]))),
        recall_by_distance=dict(sorted(by_dist.items(), key=lambda kv: _bin_order(kv[0], distance_edges_m))),
        per_class=per_class,
        settings={
            "iou_threshold": iou_threshold,
            "centre_px": centre_px,
            "min_score": min_score,
            "distance_edges_m": list(distance_edges_m),
            "ap": "COCO 101-point, IoU>=0.5",
        },
    )
