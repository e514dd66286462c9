"""Tracking metrics (HOTA, DetA, AssA, LocA, CLEAR MOT, IDF1, ID counts) through ``trackeval``.

We build the per-sequence data dict that trackeval's datasets produce after preprocessing
(contiguous ``gt_ids`` / ``tracker_ids`` per timestep and the IoU ``similarity_scores``) and call
the metric classes' ``eval_sequence`` / ``combine_sequences`` directly, so the numbers are
trackeval's own without its folder layout or its pedestrian-only class handling.

Evaluation is class-agnostic (every GT object counts, whatever its class), as in the thesis.
GT rows with ``conf == 0`` are dropped when read (MOTChallenge "ignore"), like trackeval's
``zero_marked`` handling.
"""

from __future__ import annotations

import contextlib
import io
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from evaluation.matching import boxes_array
from evaluation.sequences import Sequence


def _import_trackeval():
    # trackeval's dataset package prints a warning about optional BURST deps on import; keep stdout clean.
    with contextlib.redirect_stdout(io.StringIO()):
        import trackeval
    return trackeval


@dataclass
class TrackingMetrics:
    """Headline tracking numbers of one sequence or of all combined. Scores are fractions in [0, 1]."""

    hota: float
    deta: float
    assa: float
    loca: float
    detre: float
    detpr: float
    assre: float
    asspr: float
    mota: float
    motp: float
    idf1: float
    idsw: int
    frag: int
    ids: int  # distinct tracker ids
    gt_ids: int
    mt: int
    pt: int
    ml: int
    num_dets: int
    num_gt_dets: int
    raw: dict[str, Any] = field(default_factory=dict)  # every trackeval field (arrays as lists)

    def to_dict(self) -> dict:
        d = {k: v for k, v in self.__dict__.items() if k != "raw"}
        d["raw"] = self.raw
        return d


@dataclass
class TrackingReport:
    """Per-sequence and combined tracking metrics."""

    per_sequence: dict[str, TrackingMetrics]
    overall: TrackingMetrics
    settings: dict

    def to_dict(self) -> dict:
        return {
            "settings": self.settings,
            "overall": self.overall.to_dict(),
            "per_sequence": {k: v.to_dict() for k, v in self.per_sequence.items()},
        }


def _relabel(ids_per_t: list[list[int]]) -> tuple[list[np.ndarray], int]:
    """Map ids to 0..n-1 in sorted order, as trackeval's datasets do.

    Works on Python ints so an id that does not fit numpy's int64 (e.g. ``10**20`` from a
    hand-edited file) is remapped instead of raising OverflowError.
    """
    uniq = sorted({int(v) for ids in ids_per_t for v in ids})
    lut = {v: i for i, v in enumerate(uniq)}
    return [np.asarray([lut[int(v)] for v in ids], dtype=int) for ids in ids_per_t], len(uniq)


def box_ious(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """IoU of xyxy boxes exactly as trackeval's datasets compute their similarity scores."""
    te = _import_trackeval()
    return te.datasets._base_dataset._BaseDataset._calculate_box_ious(a, b, box_format="x0y0x1y1")


def build_trackeval_data(gt: Sequence, pred: Sequence) -> dict[str, Any]:
    """trackeval's preprocessed sequence data for one GT / prediction pair (IoU similarity)."""
    n = gt.frame_count(pred)
    g_frames, p_frames = gt.by_frame(n), pred.by_frame(n)
    gt_ids, tr_ids, sims, gt_dets, tr_dets, tr_conf = [], [], [], [], [], []
    for t in range(n):
        g, p = g_frames[t], p_frames[t]
        gt_ids.append([b.track_id for b in g])  # raw ids; _relabel makes them dense numpy ints
        tr_ids.append([b.track_id for b in p])
        ga, pa = boxes_array(g), boxes_array(p)
        gt_dets.append(ga)
        tr_dets.append(pa)
        tr_conf.append(np.asarray([b.score for b in p], dtype=float))
        sims.append(box_ious(ga, pa))
    gt_ids, num_gt_ids = _relabel(gt_ids)
    tr_ids, num_tr_ids = _relabel(tr_ids)
    return {
        "seq": gt.name,
        "num_timesteps": n,
        "num_gt_ids": num_gt_ids,
        "num_tracker_ids": num_tr_ids,
        "num_gt_dets": int(sum(len(x) for x in gt_ids)),
        "num_tracker_dets": int(sum(len(x) for x in tr_ids)),
        "gt_ids": gt_ids,
        "tracker_ids": tr_ids,
        "gt_dets": gt_dets,
        "tracker_dets": tr_dets,
        "tracker_confidences": tr_conf,
        "similarity_scores": sims,
    }


def _metric_objects():
    te = _import_trackeval()
    quiet = {"PRINT_CONFIG": False}
    return [
        te.metrics.HOTA(),
        te.metrics.CLEAR(dict(quiet, THRESHOLD=0.5)),
        te.metrics.Identity(dict(quiet, THRESHOLD=0.5)),
        te.metrics.Count(),
    ]


def _jsonable(v: Any) -> Any:
    if isinstance(v, np.ndarray):
        return [float(x) for x in v.ravel()]
    if isinstance(v, np.integer):
        return int(v)
    if isinstance(v, np.floating):
        return float(v)
    return v


def _to_metrics(res: dict[str, dict[str, Any]]) -> TrackingMetrics:
    h, c, i, n = res["HOTA"], res["CLEAR"], res["Identity"], res["Count"]

    def mean(x: Any) -> float:
        return float(np.mean(x))

    raw = {m: {k: _jsonable(v) for k, v in fields.items()} for m, fields in res.items()}
    return TrackingMetrics(
        hota=mean(h["HOTA"]),
        deta=mean(h["DetA"]),
        assa=mean(h["AssA"]),
        loca=mean(h["LocA"]),
        detre=mean(h["DetRe"]),
        detpr=mean(h["DetPr"]),
        assre=mean(h["AssRe"]),
        asspr=mean(h["AssPr"]),
        mota=float(c["MOTA"]),
        motp=float(c["MOTP"]),
        idf1=float(i["IDF1"]),
        idsw=int(c["IDSW"]),
        frag=int(c["Frag"]),
        ids=int(n["IDs"]),
        gt_ids=int(n["GT_IDs"]),
        mt=int(c["MT"]),
        pt=int(c["PT"]),
        ml=int(c["ML"]),
        num_dets=int(n["Dets"]),
        num_gt_dets=int(n["GT_Dets"]),
        raw=raw,
    )


def evaluate_tracking(gt: dict[str, Sequence], pred: dict[str, Sequence]) -> TrackingReport:
    """Run trackeval's HOTA, CLEAR, Identity and Count on every sequence and combine them.

    Args:
        gt: ground truth per sequence name.
        pred: predicted tracks per sequence name (a missing name counts as no output).
    """
    metrics = _metric_objects()
    per_seq_raw: dict[str, dict[str, dict]] = {}
    for name, g in gt.items():
        data = build_trackeval_data(g, pred.get(name) or Sequence(name=name, boxes=[]))
        per_seq_raw[name] = {m.get_name(): m.eval_sequence(data) for m in metrics}
    combined = (
        {
            m.get_name(): m.combine_sequences({s: r[m.get_name()] for s, r in per_seq_raw.items()})
            for m in metrics
        }
        if per_seq_raw
        else None
    )
    per_sequence = {s: _to_metrics(r) for s, r in per_seq_raw.items()}
    if combined is None:
        empty = Sequence(name="<empty>", boxes=[], num_frames=0)
        combined = {m.get_name(): m.eval_sequence(build_trackeval_data(empty, empty)) for m in metrics}
    return TrackingReport(
        per_sequence=per_sequence,
        overall=_to_metrics(combined),
        settings={
            "similarity": "IoU",
            "clear_threshold": 0.5,
            "idf1_threshold": 0.5,
            "hota_alphas": "0.05..0.95 step 0.05",
            "library": "trackeval",
        },
    )
