"""``eyeinsky eval tracking|detection|classification|all``: score predictions against MOT ground truth."""

from __future__ import annotations

import argparse
import math
from pathlib import Path

from app.errors import ConfigError, InputError

WHAT = {
    "tracking": ("tracking",),
    "detection": ("detection",),
    "classification": ("classification",),
    "all": ("detection", "tracking", "classification"),
}


def _summary(report) -> list[str]:
    lines = []
    if report.detection is not None:
        m = report.detection.overall

        def f(v):
            return "-" if v is None else f"{v:.3f}"

        iou = report.detection.settings["iou_threshold"]  # the --iou used, not always 0.5
        lines.append(
            f"detection: recall {f(m.centre.recall)} precision {f(m.centre.precision)} "
            f"F1 {f(m.centre.f1)} (centre rule) | F1@IoU{iou:g} {f(m.iou.f1)} | AP50 {f(m.ap50)}"
        )
    if report.tracking is not None:
        t = report.tracking.overall
        lines.append(
            f"tracking: HOTA {100 * t.hota:.2f} DetA {100 * t.deta:.2f} AssA {100 * t.assa:.2f} "
            f"IDF1 {100 * t.idf1:.2f} MOTA {100 * t.mota:.2f} IDSW {t.idsw} Frag {t.frag} IDs {t.ids}"
        )
    if report.classification is not None:
        c = report.classification

        def g(v):
            return "-" if v is None else f"{v:.3f}"

        lines.append(
            f"classification: macro-F1 per frame {g(c.per_frame.macro_f1)} ({c.per_frame.num} pairs), "
            f"per track {g(c.per_track.macro_f1)} ({c.per_track.num} tracks)"
        )
    return lines


def _check_flags(args: argparse.Namespace) -> None:
    """Refuse out-of-range numeric flags before any file is read.

    ``float()`` accepts ``nan`` and ``inf``, and NaN fails every comparison, so each check is
    written to pass only for good values (``not 0 < x``) rather than to catch bad ones.
    """
    if not (math.isfinite(args.iou) and 0 < args.iou <= 1):
        raise ConfigError(f"--iou: need a number in (0, 1], got {args.iou:g}")
    if not (math.isfinite(args.centre_px) and args.centre_px > 0):
        raise ConfigError(f"--centre-px: need a finite number of pixels > 0, got {args.centre_px:g}")
    if not (math.isfinite(args.min_score) and 0 <= args.min_score <= 1):
        raise ConfigError(f"--min-score: need a number in [0, 1], got {args.min_score:g}")
    edges = args.distance_edges
    if (
        not edges
        or not all(math.isfinite(e) for e in edges)
        or not all(b > a for a, b in zip(edges, edges[1:], strict=False))
        or not edges[0] > 0
    ):
        raise ConfigError(f"--distance-edges: need increasing positive metres, got {edges}")


def _run(args: argparse.Namespace) -> int:
    from evaluation import evaluate_sequences, load_pairs, write_report

    tasks = WHAT[args.what]
    _check_flags(args)
    if args.what == "all" and args.detections:
        gt, pred = load_pairs(args.gt, args.pred, allow_missing=args.allow_missing)
        _, dets = load_pairs(args.gt, args.detections, detections=True, allow_missing=args.allow_missing)
    else:
        gt, pred = load_pairs(
            args.gt, args.pred, detections=args.what == "detection", allow_missing=args.allow_missing
        )
        dets = None
    if "classification" in tasks and not any(p.has_labels() for p in pred.values()):
        msg = f"{args.pred}: predictions carry no class labels (MOT column 11 / jsonl 'label')"
        if args.what == "classification":
            raise InputError(msg)
        print(f"{msg}: skipping classification")
        tasks = tuple(t for t in tasks if t != "classification")
    report = evaluate_sequences(
        gt,
        pred,
        tasks=tasks,
        detections=dets,
        iou_threshold=args.iou,
        centre_px=args.centre_px,
        min_score=args.min_score,
        track_label=args.track_label,
        distance_edges_m=tuple(args.distance_edges),
    )
    out = Path(args.out)
    written = write_report(
        report, out, title=args.title or f"{args.what} evaluation", plots=not args.no_plots
    )
    for line in _summary(report):
        print(line)
    print(f"report: {written['markdown']} ({len(written)} files in {out})")
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``eval`` subcommand."""
    p = sub.add_parser("eval", help="evaluate tracks/detections/classes against MOTChallenge ground truth")
    p.add_argument("what", choices=list(WHAT), help="which metrics to compute")
    p.add_argument(
        "--gt", required=True, help="ground truth: gt.txt, or a folder of <name>/gt/gt.txt sequences"
    )
    p.add_argument(
        "--pred",
        required=True,
        help="predictions: MOT .txt or tracks.jsonl, or a folder of <name>.txt / <name>/tracks.jsonl",
    )
    p.add_argument("--detections", help="(all) separate raw detections for the detection metrics")
    p.add_argument("--out", required=True, help="output folder for report.md, report.json and plots")
    p.add_argument("--title", help="report title")
    p.add_argument("--iou", type=float, default=0.5, help="IoU threshold of a TP (default 0.5)")
    p.add_argument("--centre-px", type=float, default=3.0, help="centre-distance TP rule, px (default 3)")
    p.add_argument("--min-score", type=float, default=0.0, help="ignore predictions below this for P/R/F1")
    p.add_argument(
        "--distance-edges",
        type=float,
        nargs="+",
        default=[25.0, 50.0, 100.0],
        metavar="M",
        help="distance bin edges in metres for per-distance recall (default 25 50 100)",
    )
    p.add_argument(
        "--track-label",
        choices=("last", "majority"),
        default="last",
        help="per-track label used by the classification metrics",
    )
    p.add_argument(
        "--allow-missing",
        action="store_true",
        help="score a sequence without predictions as empty instead of failing",
    )
    p.add_argument("--no-plots", action="store_true", help="skip the PNG plots")
    p.set_defaults(func=_run)
