"""Per-track class and range accuracy of simulated runs (the simulator knows each target's class and
true range).

Each predicted box is paired with a ground-truth box of its frame (Hungarian on IoU, at least 0.5). A
track's true class is the ground-truth object it was paired with most often; its predicted class is
its last label (as ``mot.txt`` and the evaluation's ``last`` rule). Range: on every paired frame,
the relative error ``|r - true| / true``, and whether the truth lies within ``r * exp(+-2 s)``,
``s = sigma_m / range_m`` (ranges are log-normal, see ``perception/geometry/range_mixture.py``).
"""

from __future__ import annotations

import math
from collections import Counter, defaultdict
from typing import Any

import numpy as np
from scipy.optimize import linear_sum_assignment

from mavlink_bridge.targets import box_iou
from perception.types import CLASS_NAMES, UNKNOWN_LABEL

MIN_IOU = 0.5


def pairs(gt, pred) -> list[tuple[Any, Any]]:
    """(gt box, predicted box) pairs of every frame, one-to-one at IoU >= 0.5."""
    by_gt, by_pred = defaultdict(list), defaultdict(list)
    for b in gt.boxes:
        by_gt[b.frame].append(b)
    for b in pred.boxes:
        by_pred[b.frame].append(b)
    out = []
    for f, ps in by_pred.items():
        gs = by_gt.get(f, [])
        if not gs:
            continue
        iou = np.array([[box_iou(g.box, p.box) for p in ps] for g in gs])
        rows, cols = linear_sum_assignment(-iou)
        out += [(gs[r], ps[c]) for r, c in zip(rows, cols, strict=True) if iou[r, c] >= MIN_IOU]
    return out


def macro_f1(true: list[str], pred: list[str]) -> tuple[float | None, dict[str, float]]:
    """Macro-F1 over the classes in the truth or the predictions (``unknown`` counts as a miss)."""
    classes = [c for c in CLASS_NAMES if c in set(true) | set(pred)]
    f1 = {}
    for c in classes:
        tp = sum(t == c and p == c for t, p in zip(true, pred, strict=True))
        fp = sum(t != c and p == c for t, p in zip(true, pred, strict=True))
        fn = sum(t == c and p != c for t, p in zip(true, pred, strict=True))
        f1[c] = 2 * tp / (2 * tp + fp + fn) if tp + fp + fn else 0.0
    return (float(np.mean(list(f1.values()))) if f1 else None), f1


def track_classes(run, matched) -> dict[int, tuple[str, str]]:
    """Each predicted track's (true class, final label): the class of the ground-truth target it
    matched most often, and the label it carried on its last frame (``unknown`` when it had none)."""
    cls_of_gt = {b.track_id: b.label for b in run.gt.boxes}
    last: dict[int, tuple[int, str]] = {}
    for p in run.pred.boxes:
        if p.track_id not in last or p.frame >= last[p.track_id][0]:
            last[p.track_id] = (p.frame, p.label or UNKNOWN_LABEL)
    gt_of: dict[int, Counter] = defaultdict(Counter)
    for g, p in matched:
        gt_of[p.track_id][g.track_id] += 1
    return {tid: (cls_of_gt[c.most_common(1)[0][0]], last[tid][1]) for tid, c in gt_of.items()}


def floor_range(g, tg, intr) -> float | None:
    """Range of a ground-truth box with its true class's prior (``tg``: a stateless
    :class:`TargetGeometry`): what ranging would give with a perfect box and the right class."""
    from perception.geometry.target import box_angular_extent

    if g.label not in tg.cfg.size_priors:
        return None
    ang_w, ang_h = box_angular_extent(intr, g.box)
    est = tg.estimate_range(g.label, ang_w, ang_h, intr, None, True)
    return None if est is None else est.range_m


def class_and_range(runs, geometry=None, intrinsics=None) -> dict[str, Any]:
    """Per-track class macro-F1 and range error / coverage over a list of :class:`bench.common.SimRun`.

    With ``geometry`` (a ``GeometryConfig``) and the camera's ``intrinsics``, also the floor per class:
    the median error of ranging the same frames' ground-truth boxes with the true class's prior
    (the class's own size spread, which no box or filter removes; ``bench.range_floor``).
    """
    true_cls, pred_cls = [], []
    rel_err_right: list[float] = []
    err_right_cls: dict[str, list[float]] = defaultdict(list)
    floor_cls: dict[str, list[float]] = defaultdict(list)
    floor_tg = None
    if geometry is not None and intrinsics is not None:
        from perception.geometry.target import TargetGeometry

        off = geometry.size_filter.model_copy(update={"enabled": False})
        floor_tg = TargetGeometry(geometry.model_copy(update={"size_filter": off}))
    inside: dict[str, list[bool]] = defaultdict(list)
    per_scenario = {}
    for run in runs:
        matched = pairs(run.gt, run.pred)
        right_track = {}
        s_true, s_pred = [], []
        for tid, (t, lab) in track_classes(run, matched).items():
            s_true.append(t)
            s_pred.append(lab)
            right_track[tid] = t == lab
        true_cls += s_true
        pred_cls += s_pred
        by_class: dict[str, list[int]] = {}
        for t, lab in zip(s_true, s_pred, strict=True):
            by_class.setdefault(t, [0, 0])
            by_class[t][0] += t == lab
            by_class[t][1] += 1
        per_scenario[run.name] = {
            "tracks": len(s_true),
            "right": int(sum(right_track.values())),
            # true class -> [tracks labelled right, tracks]
            "per_class": {c: by_class[c] for c in CLASS_NAMES if c in by_class},
        }
        sigma = getattr(run, "range_sigma", {}) or {}
        for g, p in matched:
            r, true = p.distance_m, g.distance_m
            s = sigma.get((p.frame, p.track_id))
            if r is None or true is None or s is None or not (r > 0 and true > 0):
                continue
            inside[g.label].append(abs(math.log(true / r)) <= 2.0 * s / r)
            if right_track.get(p.track_id):
                rel_err_right.append(abs(r - true) / true)
                err_right_cls[g.label].append(abs(r - true) / true)
                fl = floor_range(g, floor_tg, intrinsics) if floor_tg is not None else None
                if fl is not None:
                    floor_cls[g.label].append(abs(fl - true) / true)
    macro, per_class = macro_f1(true_cls, pred_cls)
    all_inside = [v for vs in inside.values() for v in vs]
    return {
        "tracks": len(true_cls),
        "tracks_right": int(sum(t == p for t, p in zip(true_cls, pred_cls, strict=True))),
        "class_macro_f1": macro,
        "class_f1": per_class,
        "range_median_rel_error_right_class": float(np.median(rel_err_right)) if rel_err_right else None,
        "range_pairs_right_class": len(rel_err_right),
        "range_median_rel_error_right_class_per_class": {
            c: float(np.median(v)) for c, v in sorted(err_right_cls.items())
        },
        "range_floor_right_class": (
            float(np.median([v for vs in floor_cls.values() for v in vs])) if floor_cls else None
        ),
        "range_floor_right_class_per_class": {c: float(np.median(v)) for c, v in sorted(floor_cls.items())},
        "range_inside_2sigma": float(np.mean(all_inside)) if all_inside else None,
        "range_inside_2sigma_per_class": {c: float(np.mean(v)) for c, v in sorted(inside.items())},
        "per_scenario": per_scenario,
    }
