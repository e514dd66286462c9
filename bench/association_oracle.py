"""How much HOTA a tracker leaves to association, and how much the detector leaves to any tracker.

Two oracles over a tracker recording (``bench.tracker_replay``), scored like the real run:

- **perfect IDs**: the tracker's own reported boxes, each relabelled with the ground-truth ID it
  overlaps best in its frame (one-to-one; the rest keep a fresh ID per frame, so they stay false
  positives but never join a true track). No association rule can do better with those boxes.
- **perfect detections**: every raw detection of the frame that overlaps a ground-truth box by
  ``min_iou`` (one-to-one, best overlap first), with that ID, whatever its score, and nothing else.
  No tracker that reports detector boxes can do better; one that reports coasted predictions can
  only in the frames where the detector missed.

Comparing the compensated tracker's oracles with the uncompensated tracker's real HOTA bounds the
ego-motion ablation's ratio: with these detections, association alone cannot lift imu+flow above
``perfect IDs / none``.

A third view feeds the tracker the ground truth as its detections (:func:`truth_as_detections`):
what compensation would be worth behind a detector that misses nothing.

    python -m bench.tracker_replay oracle runs/replay/imu_flow.pkl --baseline runs/replay/none.pkl
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from evaluation import EvalBox, Sequence
from evaluation.matching import boxes_array, match_iou

# HOTA counts a pair as matched from a similarity of 0.05 (its lowest alpha): any overlap it could
# score is one an oracle may claim.
_MIN_IDS_IOU = 0.05
_FRESH_ID_BASE = 1 << 30  # far above any tracker's IDs


def _by_frame(boxes: list[EvalBox]) -> dict[int, list[EvalBox]]:
    out: dict[int, list[EvalBox]] = {}
    for b in boxes:
        out.setdefault(b.frame, []).append(b)
    return out


def perfect_ids(pred: Sequence, gt: Sequence, min_iou: float = _MIN_IDS_IOU) -> Sequence:
    """``pred``'s boxes with the ground-truth ID each overlaps best (one-to-one per frame).

    Args:
        pred: the tracker's reported boxes.
        gt: ground truth of the same sequence.
        min_iou: a box overlapping no ground-truth box by this much is a false positive: it gets an ID
            of its own, new every frame.
    """
    gt_frames = _by_frame(gt.boxes)
    fresh = _FRESH_ID_BASE
    out = []
    for frame, boxes in sorted(_by_frame(pred.boxes).items()):
        truth = gt_frames.get(frame, [])
        ids = {p: truth[g].track_id for g, p in match_iou(boxes_array(truth), boxes_array(boxes), min_iou)}
        for i, b in enumerate(boxes):
            if i not in ids:
                fresh += 1
            out.append(dataclasses.replace(b, track_id=ids.get(i, fresh)))
    return Sequence(pred.name, out, num_frames=pred.num_frames, meta=dict(pred.meta))


def perfect_detections(
    detections: list[list[Any]], gt: Sequence, num_frames: int | None, min_iou: float = 0.5
) -> Sequence:
    """The frames' raw detections that overlap a ground-truth box, with its ID, and nothing else.

    Args:
        detections: per frame, the detector's output (objects with ``box`` xyxy and ``score``).
        gt: ground truth of the same sequence.
        num_frames: length of the sequence.
        min_iou: overlap a detection needs to count as finding its target.
    """
    gt_frames = _by_frame(gt.boxes)
    out = []
    for frame, dets in enumerate(detections):
        truth = gt_frames.get(frame, [])
        if not truth or not dets:
            continue
        boxes = [EvalBox(frame, 0, tuple(float(v) for v in d.box), float(d.score)) for d in dets]
        for g, p in match_iou(boxes_array(truth), boxes_array(boxes), min_iou):
            out.append(dataclasses.replace(boxes[p], track_id=truth[g].track_id))
    return Sequence(gt.name, out, num_frames=num_frames)


def oracle_runs(
    recordings: dict[str, Any], runs: list[Any], min_det_iou: float = 0.5
) -> dict[str, list[Any]]:
    """``{"tracker": runs, "perfect IDs": ..., "perfect detections": ...}``, ``bench.common.SimRun`` lists.

    Args:
        recordings: ``bench.tracker_replay.Recording`` by scenario name.
        runs: the tracker's replay of those recordings (``bench.tracker_replay.replay``).
        min_det_iou: see :func:`perfect_detections`.
    """
    from bench.common import SimRun

    ids, dets = [], []
    for run in runs:
        rec = recordings[run.name]
        ids.append(dataclasses.replace(run, pred=perfect_ids(run.pred, run.gt)))
        frames = [inputs[0] for inputs in rec.inputs]
        oracle = perfect_detections(frames, run.gt, run.pred.num_frames, min_det_iou)
        dets.append(SimRun(run.name, run.gt, oracle, run.detections))
    return {"tracker": runs, "perfect IDs": ids, "perfect detections": dets}


def truth_as_detections(recordings: dict[str, Any]) -> dict[str, Any]:
    """The recordings with each frame's detections replaced by its ground-truth boxes (score 1): the
    tracker as it would do behind a detector that finds every visible part of every target, with the
    same homographies and timestamps."""
    from perception.types import Detection

    out = {}
    for name, rec in recordings.items():
        frames = _by_frame(rec.gt.boxes)
        inputs = [
            ([Detection(np.array(g.box, dtype=float), 1.0) for g in frames.get(f, [])], hm, ts, size)
            for f, (_, hm, ts, size) in enumerate(rec.inputs)
        ]
        out[name] = dataclasses.replace(rec, inputs=inputs)
    return out


def hota_table(columns: dict[str, list[Any]], ratios: dict[str, str] | None = None) -> str:
    """Markdown table of HOTA per scenario and overall, one column per list of runs
    (``bench.common.SimRun``, the same scenarios in each); ``ratios`` maps a column to the column it
    is divided by, shown beside its value."""
    from bench.accuracy import tracking_report

    ratios = ratios or {}
    names = [r.name for r in next(iter(columns.values()))]
    per = {}
    for k, v in columns.items():
        rep = tracking_report(v)
        per[k] = {n: 100 * m.hota for n, m in rep.per_sequence.items()}
        per[k]["overall"] = 100 * rep.overall.hota
    lines = ["| scenario | " + " | ".join(columns) + " |", "|---" * (len(columns) + 1) + "|"]
    for n in names + ["overall"]:
        cells = []
        for k in columns:
            v, ref = per[k].get(n, float("nan")), ratios.get(k)
            b = per[ref].get(n, float("nan")) if ref is not None else float("nan")
            cells.append(f"{v:.2f} ({v / b:.3f}×)" if b > 0 else f"{v:.2f}")
        lines.append(f"| {n} | " + " | ".join(cells) + " |")
    return "\n".join(lines)
