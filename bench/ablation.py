"""Ego-motion ablation: HOTA on the moving-camera scenarios with each cue set (none/flow/imu/imu+flow)."""

from __future__ import annotations

import dataclasses
from typing import TYPE_CHECKING, Any

from app.config import AppConfig
from bench.accuracy import evaluate_runs, run_suite
from bench.common import md_table

if TYPE_CHECKING:
    from sim_fixtures.sensor import AttitudeErrors

MODES = ("none", "flow", "imu", "imu+flow")


def default_scenarios() -> list[str]:
    from sim_fixtures.scenario import REPLAY_SCENARIOS, SUITE_DEFAULT

    return [s for s in SUITE_DEFAULT if s.startswith("M")] + REPLAY_SCENARIOS


def run(
    cfg: AppConfig,
    scenarios: list[str] | None = None,
    duration_s: float | None = None,
    modality: str = "rgb",
    attitude_errors: AttitudeErrors | None = None,
    seed: int = 0,
) -> tuple[dict[str, Any], str]:
    """HOTA per scenario and overall for every ego-motion mode (``attitude_errors``: the IMU cue as a
    real autopilot link delivers it; None: the simulator's exact attitude)."""
    from app.sources.sim_source import attitude_errors_of

    scenarios = scenarios or default_scenarios()
    attitude_errors = attitude_errors or attitude_errors_of(cfg.source)
    results: dict[str, Any] = {}
    for mode in MODES:
        c = cfg.model_copy(update={"egomotion": cfg.egomotion.model_copy(update={"mode": mode})})
        report = evaluate_runs(
            run_suite(c, scenarios, modality, duration_s, seed=seed, attitude_errors=attitude_errors)
        )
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
        f"{cfg.source.fps or 30:g} fps{_errors_note(attitude_errors)}"
        f"{'' if seed == 0 else f', seed {seed}'})\n\n"
        + md_table(["cues", *scenarios, "overall HOTA", "overall AssA", "IDSW"], rows)
    )
    errors = None if attitude_errors is None else dataclasses.asdict(attitude_errors)
    return {
        "scenarios": scenarios,
        "modality": modality,
        "duration_s": duration_s,
        "attitude_errors": errors,
        "seed": seed,
        "results": results,
    }, md


def _errors_note(e: AttitudeErrors | None) -> str:
    if e is None or e.exact:
        return ", exact attitude"
    return f", attitude {e.latency_s * 1000:g} ms late, held at {e.rate_hz:g} Hz, {e.noise_deg:g} deg noise"
