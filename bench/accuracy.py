"""Accuracy on the simulated suite (RGB, thermal, pseudo-IR) with the thesis's table layout (4.5-4.8).

Each scenario runs through the shipped pipeline; ``evaluation`` scores detection
(recall/precision/F1 with the thesis's 3 px centre rule, AP50) and tracking (HOTA, DetA, AssA,
Frag, IDSW, IDs). A full report per modality (markdown, JSON, plots) goes to
``<out>/accuracy/<modality>/``.
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

from app.config import AppConfig
from app.runtime.build import build_pipeline
from app.sources.sim_source import SimSource, attitude_errors_of
from bench.class_range import class_and_range
from bench.common import SimRun, md_table, run_sequence

if TYPE_CHECKING:
    from collections.abc import Callable

    from app.runtime.pipeline import Pipeline
    from sim_fixtures.sensor import AttitudeErrors

# name -> (pipeline modality, simulator image)
MODALITIES = {"rgb": ("rgb", "rgb"), "thermal": ("ir", "thermal"), "pseudo_ir": ("ir", "pseudo_ir")}
BARS = {"rgb": 60.0, "thermal": 50.0}  # HOTA the integrator checks


def default_scenarios() -> list[str]:
    from sim_fixtures.scenario import SUITE_DEFAULT

    return list(SUITE_DEFAULT)


def sim_intrinsics(cfg: AppConfig):
    """The simulated camera's intrinsics (``run_suite`` renders at ``source.sim_width`` x
    ``sim_height`` with ``source.hfov_rad``)."""
    from perception.types import CameraIntrinsics

    return CameraIntrinsics.from_hfov(cfg.source.sim_width, cfg.source.sim_height, cfg.source.hfov_rad)


def run_suite(
    cfg: AppConfig,
    scenarios: list[str],
    modality: str,
    duration_s: float | None,
    seed: int = 0,
    attitude_errors: AttitudeErrors | None = None,
    on_pipeline: Callable[[str, Pipeline], None] | None = None,
) -> list[SimRun]:
    """One :class:`SimRun` per scenario for one of :data:`MODALITIES` (``attitude_errors``: how the
    attitude handed to the pipeline departs from the rendered one; None: ``source.sim_attitude_*``;
    ``on_pipeline(name, pipeline)``: called before each scenario runs, e.g. to wrap a stage)."""
    pipe_mod, image = MODALITIES[modality]
    attitude_errors = attitude_errors or attitude_errors_of(cfg.source)
    runs = []
    for name in scenarios:
        src = SimSource(
            name,
            pipe_mod,
            seed=seed,
            width=cfg.source.sim_width,
            height=cfg.source.sim_height,
            hfov=cfg.source.hfov_rad,
            duration_s=duration_s,
            ir_image=image,
            fps=cfg.source.fps,
            attitude_errors=attitude_errors,
        )
        desc = src.info.extra.get("description", "")
        meta = {"description": desc, "modality": modality}
        first = desc.split(",", 1)[0].strip()
        if first in ("Stationary", "Moving"):  # the thesis's Camera column
            meta["camera"] = first
        pipeline = build_pipeline(cfg, pipe_mod)
        if on_pipeline is not None:
            on_pipeline(name, pipeline)
        runs.append(run_sequence(cfg, src, pipeline, name, meta))
    return runs


def evaluate_runs(runs: list[SimRun]):
    """``EvalReport`` of a list of runs (detection and tracking)."""
    from evaluation import evaluate_sequences

    return evaluate_sequences(
        {r.name: r.gt for r in runs},
        {r.name: r.pred for r in runs},
        tasks=("detection", "tracking"),
        detections={r.name: r.detections for r in runs},
    )


def tracking_report(runs: list[SimRun]):
    """``TrackingReport`` of a list of runs, tracking only: per scenario and combined from one
    trackeval pass (scoring each run alone and then all of them would run it twice)."""
    from evaluation import evaluate_tracking

    return evaluate_tracking({r.name: r.gt for r in runs}, {r.name: r.pred for r in runs})


def headline(report) -> dict[str, Any]:
    """Overall numbers of a report (scores in percent for tracking, fractions for detection)."""
    d, t = report.detection.overall, report.tracking.overall
    return {
        "Recall": d.centre.recall,
        "Precision": d.centre.precision,
        "F1": d.centre.f1,
        "AP50": d.ap50,
        "HOTA": 100 * t.hota,
        "DetA": 100 * t.deta,
        "AssA": 100 * t.assa,
        "Frag": t.frag,
        "IDSW": t.idsw,
        "IDs": t.ids,
    }


def thin_curve(recall, precision, points: int = 101) -> dict[str, list[float]]:
    """At most ``points`` evenly spaced points of a PR curve (the JSON keeps a plot's worth, not every
    detection)."""
    r, p = list(recall or []), list(precision or [])
    if len(r) > points:
        idx = sorted({round(i * (len(r) - 1) / (points - 1)) for i in range(points)})
        r, p = [r[i] for i in idx], [p[i] for i in idx]
    return {"recall": [round(float(v), 5) for v in r], "precision": [round(float(v), 5) for v in p]}


def class_range_table(results: dict[str, Any]) -> str:
    """Per-track class and range accuracy per modality (``bench.class_range``), as markdown."""

    def pct(v):
        return "-" if v is None else f"{100 * v:.1f} %"

    rows = []
    for m, r in results.items():
        cr = r["class_range"]
        per_class = ", ".join(f"{c} {pct(v)}" for c, v in cr["range_inside_2sigma_per_class"].items())
        err_cls = cr.get("range_median_rel_error_right_class_per_class") or {}
        floor_cls = cr.get("range_floor_right_class_per_class") or {}
        per_class_err = ", ".join(
            f"{c} {pct(v)}" + (f" (floor {pct(floor_cls[c])})" if c in floor_cls else "")
            for c, v in err_cls.items()
        )
        rows.append(
            [
                m,
                cr["tracks"],
                cr["tracks_right"],
                "-" if cr["class_macro_f1"] is None else f"{cr['class_macro_f1']:.3f}",
                ", ".join(f"{c} {v:.2f}" for c, v in cr["class_f1"].items()),
                pct(cr["range_median_rel_error_right_class"]),
                pct(cr.get("range_floor_right_class")),
                per_class_err or "-",
                pct(cr["range_inside_2sigma"]),
                per_class,
            ]
        )
    head = [
        "modality",
        "tracks",
        "class right",
        "class macro-F1 (per track)",
        "per-class F1",
        "median range error (class right)",
        "floor (true box and class)",
        "median range error per class (floor)",
        "true range within ±2σ (all)",
        "within ±2σ per class",
    ]
    scen_rows = [
        [m, name, ", ".join(f"{c} {k}/{n}" for c, (k, n) in sc.get("per_class", {}).items())]
        for m, r in results.items()
        for name, sc in r["class_range"]["per_scenario"].items()
    ]
    return (
        "### Per-track class and range (bench/class_range.py)\n\n"
        + md_table(head, rows)
        + "\n\nTracks of the right class per scenario (true class: right/tracks)\n\n"
        + md_table(["modality", "scenario", "per class"], scen_rows)
    )


def run(
    cfg: AppConfig,
    out_dir: Path,
    scenarios: list[str] | None = None,
    duration_s: float | None = None,
    modalities: tuple[str, ...] = tuple(MODALITIES),
    plots: bool = True,
    seed: int = 0,
) -> tuple[dict[str, Any], str]:
    """Every modality over ``scenarios``; full reports under ``out_dir/accuracy``. ``seed`` renders
    another instance of every scenario (0: the suite the README reports; others: held-out checks)."""
    from evaluation import render_markdown, write_report

    scenarios = scenarios or default_scenarios()
    results: dict[str, Any] = {}
    md = []
    for m in modalities:
        runs = run_suite(cfg, scenarios, m, duration_s, seed=seed)
        report = evaluate_runs(runs)
        title = f"Sim suite, {m}"
        write_report(report, out_dir / "accuracy" / m, title=title, plots=plots)
        results[m] = {
            "overall": headline(report),
            "per_sequence": {n: report.tracking.per_sequence[n].hota * 100 for n in report.sequences},
            "pr_curve": thin_curve(report.detection.overall.pr_recall, report.detection.overall.pr_precision),
            "class_range": class_and_range(runs, cfg.geometry, sim_intrinsics(cfg)),
        }
        md.append(render_markdown(report, title).replace("# " + title, "## " + title, 1))
    rows = []
    for m, r in results.items():
        o = r["overall"]
        bar = BARS.get(m)
        verdict = "" if bar is None else ("PASS" if o["HOTA"] >= bar else "FAIL") + f" (HOTA >= {bar:g})"
        rows.append(
            [
                m,
                o["Recall"],
                o["Precision"],
                o["F1"],
                o["AP50"],
                o["HOTA"],
                o["DetA"],
                o["AssA"],
                o["IDSW"],
                o["IDs"],
                verdict,
            ]
        )
    head = ["modality", "Recall", "Precision", "F1", "AP50", "HOTA", "DetA", "AssA", "IDSW", "IDs", "bar"]
    summary_cr = class_range_table(results)
    summary = (
        f"## Sim suite accuracy ({len(scenarios)} scenarios, "
        f"{'full length' if duration_s is None else f'{duration_s:g} s each'}"
        f"{'' if seed == 0 else f', seed {seed}'})\n\n" + md_table(head, rows) + "\n\n" + summary_cr
    )
    return {
        "scenarios": scenarios,
        "duration_s": duration_s,
        "seed": seed,
        "results": results,
    }, summary + "\n\n" + "\n".join(md)
