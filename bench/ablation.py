"""Ego-motion ablation: HOTA on the moving-camera scenarios with each cue set (none/flow/imu/imu+flow)."""

from __future__ import annotations

from typing import Any

from app.config import AppConfig
from bench.accuracy import evaluate_runs, run_suite
from bench.common import md_table

MODES = ("none", "flow", "imu", "imu+flow")


def default_scenarios() -> list[str]:
    from sim_fixtures.scenario import REPLAY_SCENARIOS, SUITE_DEFAULT

    return [s for s in SUITE_DEFAULT if s.startswith("M")] + REPLAY_SCENARIOS


def run(
    cfg: AppConfig, scenarios: list[str] | None = None, duration_s: float | None = None, modality: str = "rgb"
) -> tuple[dict[str, Any], str]:
    """HOTA per scenario and overall for every ego-motion mode."""
    scenarios = scenarios or default_scenarios()
    results: dict[str, Any] = {}
    for mode in MODES:
        c = cfg.model_copy(update={"egomotion": cfg.egomotion.model_copy(update={"mode": mode})})
        report = evaluate_runs(run_suite(c, scenarios, modality, duration_s))
        tr = report.tracking
        results[mode] = {
            "overall": {
                "HOTA": 100 * tr.overall.hota,
                "DetA": 100 * tr.overall.deta,
                "AssA": 100 * tr.overall.assa,
                "IDSW": tr.overall.idsw,
            },
            "per_sequence": {n: 100 * tr.per_sequence[n].hota for n in report.sequences},
        }
    rows = [
        [
            m,
            *(results[m]["per_sequence"][s] for s in scenarios),
            results[m]["overall"]["HOTA"],
            results[m]["overall"]["AssA"],
            results[m]["overall"]["IDSW"],
        ]
        for m in MODES
    ]
    md = (
        f"## Ego-motion ablation (HOTA, {modality}, "
        f"{'full length' if duration_s is None else f'{duration_s:g} s per scenario'}, "
        f"{cfg.source.fps or 30:g} fps)\n\n"
        + md_table(["cues", *scenarios, "overall HOTA", "overall AssA", "IDSW"], rows)
    )
    return {"scenarios": scenarios, "modality": modality, "duration_s": duration_s, "results": results}, md
