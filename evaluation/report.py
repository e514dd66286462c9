"""One evaluation run over many sequences, and its report: markdown tables, JSON and PNG plots."""

from __future__ import annotations

import json
import logging
import math
from collections.abc import Iterable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from evaluation.classification import ClassificationReport, evaluate_classification
from evaluation.detection import DetectionReport, evaluate_detection
from evaluation.sequences import Sequence
from evaluation.tracking import TrackingReport, evaluate_tracking
from perception.types import CLASS_NAMES

TASKS = ("detection", "tracking", "classification")

log = logging.getLogger(__name__)


@dataclass
class EvalReport:
    """Results of :func:`evaluate_sequences`; any task not asked for is None."""

    sequences: list[str]
    info: dict[str, dict[str, Any]]  # per sequence: meta + frames + GT identities
    detection: DetectionReport | None = None
    tracking: TrackingReport | None = None
    classification: ClassificationReport | None = None
    settings: dict[str, Any] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {
            "sequences": self.sequences,
            "info": self.info,
            "settings": self.settings,
            "detection": None if self.detection is None else self.detection.to_dict(),
            "tracking": None if self.tracking is None else self.tracking.to_dict(),
            "classification": None if self.classification is None else self.classification.to_dict(),
        }


def evaluate_sequences(
    gt: dict[str, Sequence],
    pred: dict[str, Sequence],
    tasks: Iterable[str] = TASKS,
    detections: dict[str, Sequence] | None = None,
    iou_threshold: float = 0.5,
    centre_px: float = 3.0,
    min_score: float = 0.0,
    track_label: str = "last",
    distance_edges_m: tuple[float, ...] = (25.0, 50.0, 100.0),
) -> EvalReport:
    """Evaluate predictions of every GT sequence.

    Args:
        gt: ground truth per sequence name.
        pred: predicted tracks per sequence name (used for tracking and classification, and for
            detection unless ``detections`` is given).
        tasks: any of ``"detection"``, ``"tracking"``, ``"classification"``.
        detections: raw detections per sequence for the detection metrics (default: ``pred``).
        iou_threshold: IoU of a detection TP and of classification pairing.
        centre_px: the thesis's centre-distance TP threshold.
        min_score: predictions below it are ignored for detection P/R/F1.
        track_label: per-track label rule of the classification metrics (``"last"`` / ``"majority"``).
        distance_edges_m: bin edges (m) of the per-distance recall when GT boxes carry distances.
    """
    tasks = tuple(tasks)
    bad = [t for t in tasks if t not in TASKS]
    if bad:
        raise ValueError(f"unknown evaluation task(s) {bad}; choose from {TASKS}")
    names = list(gt)
    info = {}
    for n in names:
        g = gt[n]
        p = pred.get(n)
        for other in (p, (detections or {}).get(n)):
            late = sum(b.frame >= g.frame_count(other) for b in other.boxes) if other is not None else 0
            if late:
                log.warning(
                    "%s: %d prediction(s) after the last frame (%d) of %s are ignored",
                    other.source or n,
                    late,
                    g.frame_count(other),
                    n,
                )
        info[n] = {
            **g.meta,
            "frames": g.frame_count(p),
            "gt_ids": len(g.track_ids),
            "gt_source": g.source,
            "pred_source": p.source if p else "",
        }
    report = EvalReport(
        sequences=names,
        info=info,
        settings={
            "tasks": list(tasks),
            "iou_threshold": iou_threshold,
            "centre_px": centre_px,
            "min_score": min_score,
            "track_label": track_label,
            "distance_edges_m": list(distance_edges_m),
        },
    )
    if "detection" in tasks:
        report.detection = evaluate_detection(
            gt,
            detections if detections is not None else pred,
            iou_threshold=iou_threshold,
            centre_px=centre_px,
            min_score=min_score,
            distance_edges_m=distance_edges_m,
        )
    if "tracking" in tasks:
        report.tracking = evaluate_tracking(gt, pred)
    if "classification" in tasks:
        report.classification = evaluate_classification(
            gt, pred, iou_threshold=iou_threshold, track_label=track_label
        )
    return report


# ----------------------------------------------------------------------------------------- markdown


def _f(v: float | None, nd: int = 3, scale: float = 1.0) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v * scale:.{nd}f}"


def _table(header: list[str], rows: list[list[str]]) -> list[str]:
    out = ["| " + " | ".join(header) + " |", "|" + "|".join("---" for _ in header) + "|"]
    out += ["| " + " | ".join(r) + " |" for r in rows]
    return out + [""]


def _desc_cols(report: EvalReport) -> list[str]:
    """Prefix columns: ID, Description, Objects, Camera, ... (the thesis's tables), as present in meta."""
    present = [
        k
        for k in ("description", "camera", "modality", "distance_bin")
        if any(k in report.info[n] for n in report.sequences)
    ]
    cols = (
        ["id", *present[:1], "gt_ids", *present[1:]]
        if "description" in present
        else ["id", "gt_ids", *present]
    )
    return cols


_COL_TITLES = {"id": "ID", "gt_ids": "Objects", "distance_bin": "Distance"}


def _prefix_header(cols: list[str]) -> list[str]:
    return [_COL_TITLES.get(c, c.replace("_", " ").capitalize()) for c in cols]


def _seq_prefix(report: EvalReport, name: str, cols: list[str]) -> list[str]:
    inf = report.info[name]
    return [name if c == "id" else str(inf.get(c, "")) for c in cols]


def _overall_prefix(report: EvalReport, cols: list[str]) -> list[str]:
    total = str(sum(report.info[n]["gt_ids"] for n in report.sequences))
    return ["Overall" if c == "id" else total if c == "gt_ids" else "" for c in cols]


def render_markdown(report: EvalReport, title: str) -> str:
    """The report as markdown: per-scenario tables in the layout of the thesis's tables 4.4-4.8."""
    keys = _desc_cols(report)
    head = _prefix_header(keys)
    blank = _overall_prefix(report, keys)
    lines = [
        f"# {title}",
        "",
        f"{len(report.sequences)} sequence(s). Settings: "
        + ", ".join(f"{k}={v}" for k, v in report.settings.items()),
        "",
    ]
    det = report.detection
    if det is not None:
        lines += [
            "## Detection",
            "",
            f"TP rule for Recall/Precision/F1: box centres < {det.settings['centre_px']:g} px apart "
            f"(the thesis's rule); `@IoU` columns: IoU >= {det.settings['iou_threshold']:g}. "
            "AP50: COCO 101-point.",
            "",
        ]
        hdr = head + ["Recall", "Precision", "F1", "AP50", "Recall@IoU", "Precision@IoU", "F1@IoU"]

        def drow(prefix: list[str], m) -> list[str]:
            return prefix + [
                _f(m.centre.recall),
                _f(m.centre.precision),
                _f(m.centre.f1),
                _f(m.ap50, 4),
                _f(m.iou.recall),
                _f(m.iou.precision),
                _f(m.iou.f1),
            ]

        rows = [drow(_seq_prefix(report, n, keys), det.per_sequence[n]) for n in report.sequences]
        rows.append(drow(blank, det.overall))
        lines += _table(hdr, rows)
        if det.recall_by_class:
            lines += ["### Recall per GT class (class-agnostic matching)", ""]
            lines += _table(
                ["Class", "GT boxes", "Recall", "Recall@IoU"],
                [
                    [c, str(g.num_gt), _f(g.recall_centre), _f(g.recall_iou)]
                    for c, g in det.recall_by_class.items()
                ],
            )
        if det.recall_by_distance:
            lines += ["### Recall per distance bin", ""]
            lines += _table(
                ["Distance", "GT boxes", "Recall", "Recall@IoU"],
                [
                    [c, str(g.num_gt), _f(g.recall_centre), _f(g.recall_iou)]
                    for c, g in det.recall_by_distance.items()
                ],
            )
        if det.per_class:
            lines += ["### Class-aware detection (predictions labelled c vs GT of class c)", ""]
            lines += _table(
                ["Class", "GT boxes", "Recall", "Precision", "F1", "AP50"],
                [
                    [
                        c,
                        str(m.num_gt),
                        _f(m.centre.recall),
                        _f(m.centre.precision),
                        _f(m.centre.f1),
                        _f(m.ap50, 4),
                    ]
                    for c, m in det.per_class.items()
                ],
            )
    trk = report.tracking
    if trk is not None:
        lines += [
            "## Tracking",
            "",
            "trackeval 1.3.0 (HOTA, CLEAR, Identity), IoU similarity; scores in %.",
            "",
        ]
        hdr = head + ["HOTA", "DetA", "AssA", "LocA", "IDF1", "MOTA", "Frag", "IDSW", "IDs"]

        def trow(prefix: list[str], m) -> list[str]:
            return prefix + [
                _f(m.hota, 2, 100),
                _f(m.deta, 2, 100),
                _f(m.assa, 2, 100),
                _f(m.loca, 2, 100),
                _f(m.idf1, 2, 100),
                _f(m.mota, 2, 100),
                str(m.frag),
                str(m.idsw),
                str(m.ids),
            ]

        rows = [trow(_seq_prefix(report, n, keys), trk.per_sequence[n]) for n in report.sequences]
        rows.append(trow(blank, trk.overall))
        lines += _table(hdr, rows)
    cls = report.classification
    if cls is not None:
        lines += [
            "## Classification",
            "",
            f"Predictions paired with GT at IoU >= {cls.settings['iou_threshold']:g}; per-track label: "
            f"{cls.settings['track_label']}.",
            "",
        ]
        for level, cm in (("per frame", cls.per_frame), ("per track", cls.per_track)):
            lines += [f"### {level.capitalize()} ({cm.num} samples)", ""]
            rows = [
                [c, str(int(cm.matrix[i].sum())), _f(cm.recall(c)), _f(cm.precision(c)), _f(cm.f1(c))]
                for i, c in enumerate(CLASS_NAMES)
            ]
            rows.append(["Macro", str(cm.num), "", "", _f(cm.macro_f1)])
            lines += _table(["Class", "Support", "Recall", "Precision", "F1"], rows)
            lines += ["Confusion (rows GT, columns predicted):", ""]
            lines += _table(
                ["GT \\ pred", *cm.to_dict()["cols"]],
                [[c, *[str(v) for v in cm.matrix[i]]] for i, c in enumerate(CLASS_NAMES)],
            )
        lines += ["### Per-frame recall per scenario", ""]
        rows = [
            _seq_prefix(report, n, keys)
            + [_f(cls.per_sequence[n][0].recall(c)) for c in CLASS_NAMES]
            + [_f(cls.per_sequence[n][0].macro_f1)]
            for n in report.sequences
        ]
        lines += _table(head + [c.capitalize() for c in CLASS_NAMES] + ["Macro F1"], rows)
    return "\n".join(lines)


# -------------------------------------------------------------------------------------------- plots


def _plots(report: EvalReport, out: Path, title: str) -> list[Path]:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    files: list[Path] = []
    det, trk, cls = report.detection, report.tracking, report.classification
    names = report.sequences
    x = np.arange(len(names))
    if det is not None:
        fig, ax = plt.subplots(figsize=(5, 4))
        ax.plot(
            det.overall.pr_recall, det.overall.pr_precision, lw=2, label=f"all (AP50 {_f(det.overall.ap50)})"
        )
        for c, m in det.per_class.items():
            ax.plot(m.pr_recall, m.pr_precision, lw=1, label=f"{c} (AP50 {_f(m.ap50)})")
        ax.set(
            xlabel="recall",
            ylabel="precision (interpolated)",
            xlim=(0, 1),
            ylim=(0, 1.02),
            title=f"{title}: PR curve, IoU 0.5",
        )
        ax.legend(fontsize=8)
        fig.tight_layout()
        files.append(out / "pr_curve.png")
        fig.savefig(files[-1], dpi=100)
        plt.close(fig)

        def _v(v):
            return 0.0 if v is None else v

        fig, ax = plt.subplots(figsize=(max(5, 0.6 * len(names) + 2), 4))
        for k, (lab, get) in enumerate(
            (
                ("recall", lambda m: m.centre.recall),
                ("precision", lambda m: m.centre.precision),
                ("F1", lambda m: m.centre.f1),
                ("AP50", lambda m: m.ap50),
            )
        ):
            ax.bar(x + (k - 1.5) * 0.2, [_v(get(det.per_sequence[n])) for n in names], 0.2, label=lab)
        ax.set(xticks=x, ylim=(0, 1.05), title=f"{title}: detection per scenario")
        ax.set_xticklabels(names, rotation=45, ha="right")
        ax.legend(fontsize=8)
        fig.tight_layout()
        files.append(out / "detection_per_scenario.png")
        fig.savefig(files[-1], dpi=100)
        plt.close(fig)
    if trk is not None:
        fig, ax = plt.subplots(figsize=(max(5, 0.6 * len(names) + 2), 4))
        for k, (attr, lab) in enumerate((("hota", "HOTA"), ("deta", "DetA"), ("assa", "AssA"))):
            ax.bar(
                x + (k - 1) * 0.27, [100 * getattr(trk.per_sequence[n], attr) for n in names], 0.27, label=lab
            )
        ax.set(xticks=x, ylim=(0, 105), ylabel="%", title=f"{title}: tracking per scenario")
        ax.set_xticklabels(names, rotation=45, ha="right")
        ax.legend(fontsize=8)
        fig.tight_layout()
        files.append(out / "tracking_per_scenario.png")
        fig.savefig(files[-1], dpi=100)
        plt.close(fig)
    if cls is not None:
        for level, cm in (("frame", cls.per_frame), ("track", cls.per_track)):
            fig, ax = plt.subplots(figsize=(5.5, 4.5))
            m = cm.matrix.astype(float)
            norm = m / np.maximum(m.sum(axis=1, keepdims=True), 1)
            ax.imshow(norm, cmap="Blues", vmin=0, vmax=1)
            cols = cm.to_dict()["cols"]
            ax.set_xticks(range(len(cols)), cols, rotation=30, ha="right")
            ax.set_yticks(range(len(CLASS_NAMES)), CLASS_NAMES)
            for i in range(m.shape[0]):
                for j in range(m.shape[1]):
                    ax.text(
                        j,
                        i,
                        f"{int(m[i, j])}",
                        ha="center",
                        va="center",
                        color="white" if norm[i, j] > 0.5 else "black",
                        fontsize=8,
                    )
            ax.set(
                xlabel="predicted",
                ylabel="ground truth",
                title=f"{title}: confusion per {level} (macro-F1 {_f(cm.macro_f1)})",
            )
            fig.tight_layout()
            files.append(out / f"confusion_per_{level}.png")
            fig.savefig(files[-1], dpi=100)
            plt.close(fig)
    return files


def _json_default(o: Any) -> Any:
    import numpy as np

    if isinstance(o, np.integer):
        return int(o)
    if isinstance(o, np.floating):
        return float(o)
    if isinstance(o, np.ndarray):
        return o.tolist()
    return str(o)


def _clean(v: Any) -> Any:
    """NaN/inf to None so the JSON is standard."""
    if isinstance(v, float) and not math.isfinite(v):
        return None
    if isinstance(v, dict):
        return {k: _clean(x) for k, x in v.items()}
    if isinstance(v, list | tuple):
        return [_clean(x) for x in v]
    return v


def write_report(
    report: EvalReport, out_dir: str | Path, title: str = "Evaluation", plots: bool = True
) -> dict[str, Path]:
    """Write ``report.md``, ``report.json`` (every number) and PNG plots into ``out_dir``.

    Returns:
        Paths written, by kind (``markdown``, ``json`` and one key per plot file stem).
    """
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    md = out / "report.md"
    md.write_text(render_markdown(report, title) + "\n")
    js = out / "report.json"
    js.write_text(
        json.dumps(
            _clean(json.loads(json.dumps({"title": title, **report.to_dict()}, default=_json_default))),
            indent=1,
        )
    )
    written = {"markdown": md, "json": js}
    if plots:
        for p in _plots(report, out, title):
            written[p.stem] = p
    return written
