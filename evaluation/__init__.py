"""Evaluation harness: detection (P/R/F1, AP50), tracking (trackeval HOTA/CLEAR/IDF1), classification.

Library API::

    from evaluation import evaluate_sequences, write_report, load_pairs
    gt, pred = load_pairs("runs/sim", "runs/pred")          # or build Sequence objects directly
    report = evaluate_sequences(gt, pred)
    write_report(report, "runs/eval", title="Sim suite, RGB")
"""

from evaluation.classification import (
    ClassificationReport,
    ConfusionResult,
    evaluate_classification,
)
from evaluation.detection import DetectionMetrics, DetectionReport, evaluate_detection
from evaluation.io import (
    load_pairs,
    read_mot_gt,
    read_mot_pred,
    read_predictions,
    read_tracks_jsonl,
    write_mot_gt,
    write_mot_pred,
)
from evaluation.report import EvalReport, evaluate_sequences, render_markdown, write_report
from evaluation.sequences import EvalBox, Sequence, sequence_from_gt_objects
from evaluation.tracking import TrackingMetrics, TrackingReport, evaluate_tracking

__all__ = [
    "ClassificationReport",
    "ConfusionResult",
    "DetectionMetrics",
    "DetectionReport",
    "EvalBox",
    "EvalReport",
    "Sequence",
    "TrackingMetrics",
    "TrackingReport",
    "evaluate_classification",
    "evaluate_detection",
    "evaluate_sequences",
    "evaluate_tracking",
    "load_pairs",
    "read_mot_gt",
    "read_mot_pred",
    "read_predictions",
    "read_tracks_jsonl",
    "render_markdown",
    "sequence_from_gt_objects",
    "write_mot_gt",
    "write_mot_pred",
    "write_report",
]
