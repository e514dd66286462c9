"""Ego-motion ablation: HOTA on the moving-camera scenarios with each cue set (none/flow/imu/imu+flow)."""

from __future__ import annotations

import dataclasses
from pathlib import Path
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


BAR_MEDIAN = 1.25  # compensated / uncompensated HOTA on the SITL-attitude scenarios, median over seeds
BAR_FLOOR = 0.98  # ... and on every scenario of every seed: compensation never loses
BAR_IDSW = 1.0  # imu+flow ID switches per scenario, as the mean over seeds (at most)


def _ratio(compensated: float, uncompensated: float) -> float:
    """compensated / uncompensated HOTA; 1 where both are zero (nothing detected either way: the
    compensation did not lose)."""
    if compensated <= 1e-9 and uncompensated <= 1e-9:
        return 1.0
    return compensated / max(uncompensated, 1e-9)


def find_recordings(folder: Path, seeds: list[int] | None = None) -> dict[str, dict[int, Path]]:
    """``{prefix: {seed: path}}`` of the files ``PREFIX_imuflow_sSEED.pkl`` in ``folder``
    (``bench.tracker_replay record`` with ``egomotion.mode: imu+flow``)."""
    import re

    out: dict[str, dict[int, Path]] = {}
    for path in sorted(folder.glob("*_imuflow_s*.pkl")):
        m = re.fullmatch(r"(.+)_imuflow_s(\d+)\.pkl", path.name)
        if m and (not seeds or int(m.group(2)) in seeds):
            out.setdefault(m.group(1), {})[int(m.group(2))] = path
    return out


def _replay_groups(groups: dict[str, dict[int, dict]]) -> dict[int, list[str]]:
    """seed -> the recording groups holding SITL-attitude scenarios for it."""
    out: dict[int, list[str]] = {}
    for prefix, by_seed in groups.items():
        for seed, d in by_seed.items():
            if d["replay_ratio"] is not None:
                out.setdefault(seed, []).append(prefix)
    return out


def run_replays(
    folder: Path, seeds: list[int] | None = None, settings: list[str] | None = None, noise_px: float = 0.0
) -> tuple[dict[str, Any], str]:
    """The ego-motion bar from recordings: today's tracker replayed on each seed's compensated
    (imu+flow) recording and on the same without its homographies; HOTA ratio per scenario, the
    median over seeds of the SITL-attitude scenarios' combined ratio, and the smallest ratio anywhere.
    With ``noise_px``, also how many cells fall under the floor when the only change to the imu+flow
    replay is that much random translation on each homography (:mod:`bench.cell_noise`)."""
    import statistics

    from app.config import load_app_config
    from bench.accuracy import tracking_report
    from bench.tracker_replay import jittered, load, replay, tracker_config, without_motion

    cfg = tracker_config(load_app_config(None, {}).tracker.model_dump(), settings or [])
    groups = find_recordings(folder, seeds)
    if not groups:
        raise ValueError(f"{folder}: no PREFIX_imuflow_sSEED.pkl recordings")
    data: dict[str, Any] = {"groups": {}}
    parts, replay_ratios, floor = [], [], (float("inf"), "")
    cells, under, noise_under = 0, 0, 0
    idsw: dict[str, list[int]] = {}  # "prefix scenario" -> imu+flow ID switches per seed
    # seed -> cue set -> that seed's SITL-attitude recordings of every group (T1-T3 and T4-T5 may be
    # recorded apart): the bar's ratio of a seed is over all of them together.
    pooled: dict[int, dict[str, dict]] = {}
    for prefix, by_seed in groups.items():
        rows, names = [], None
        for seed, path in sorted(by_seed.items()):
            comp = load(path)
            recs = {"none": without_motion(comp), "imu+flow": comp}
            reps = {k: tracking_report(replay(v, cfg)) for k, v in recs.items()}
            names = names or list(reps["none"].per_sequence)
            hota = {k: {n: 100 * r.per_sequence[n].hota for n in names} for k, r in reps.items()}
            ratio = {n: _ratio(hota["imu+flow"][n], hota["none"][n]) for n in names}
            cells, under = cells + len(names), under + sum(r < BAR_FLOOR for r in ratio.values())
            if noise_px > 0:
                noisy = tracking_report(replay(jittered(comp, noise_px, seed), cfg)).per_sequence
                noise_under += sum(
                    _ratio(100 * noisy[n].hota, hota["imu+flow"][n]) < BAR_FLOOR for n in names
                )
            for n in names:
                floor = min(floor, (ratio[n], f"{n}, seed {seed}"))
                idsw.setdefault(f"{prefix} {n}", []).append(reps["imu+flow"].per_sequence[n].idsw)
            replay_names = [n for n in names if n.startswith("T")]
            combined = None
            o = {k: 100 * r.overall.hota for k, r in reps.items()}
            if replay_names == names:
                combined = o["imu+flow"] / max(o["none"], 1e-9)
                replay_ratios.append(combined)
            elif replay_names:
                sub = {k: {n: recs[k][n] for n in replay_names} for k in recs}
                t = {k: 100 * tracking_report(replay(v, cfg)).overall.hota for k, v in sub.items()}
                combined = t["imu+flow"] / max(t["none"], 1e-9)
                replay_ratios.append(combined)
            for k in recs if replay_names else ():
                pooled.setdefault(seed, {}).setdefault(k, {}).update({n: recs[k][n] for n in replay_names})
            rows.append(
                [
                    seed,
                    *(f"{hota['none'][n]:.1f}/{hota['imu+flow'][n]:.1f} ({ratio[n]:.2f})" for n in names),
                    f"{o['none']:.2f}/{o['imu+flow']:.2f}",
                    "" if combined is None else f"{combined:.2f}",
                ]
            )
            data["groups"].setdefault(prefix, {})[seed] = {
                "hota": hota,
                "ratio": ratio,
                "replay_ratio": combined,
            }
        parts.append(
            f"### {prefix}\n\n" + md_table(["seed", *names, "overall none/imu+flow", "T ratio"], rows)
        )
    if any(len(groups_of) > 1 for groups_of in _replay_groups(data["groups"]).values()):
        per_seed = {}
        for seed, sub in sorted(pooled.items()):
            t = {k: 100 * tracking_report(replay(v, cfg)).overall.hota for k, v in sub.items()}
            per_seed[seed] = t["imu+flow"] / max(t["none"], 1e-9)
        replay_ratios = list(per_seed.values())
        data["replay_ratio_per_seed"] = per_seed
    med = statistics.median(replay_ratios) if replay_ratios else None
    data.update({"replay_median_ratio": med, "min_ratio": floor[0], "min_at": floor[1]})
    mean_idsw = {k: statistics.mean(v) for k, v in idsw.items()}
    over = sorted((k for k, v in mean_idsw.items() if v > BAR_IDSW), key=lambda k: -mean_idsw[k])
    data.update({"idsw_mean_per_scenario": mean_idsw, "idsw_over_bar": over})
    verdict = [
        f"- SITL-attitude scenarios, imu+flow / none HOTA, median over {len(replay_ratios)} seed(s): "
        + (f"{med:.3f} (bar >= {BAR_MEDIAN}: {'PASS' if med >= BAR_MEDIAN else 'FAIL'})" if med else "n/a"),
        f"- smallest ratio on any scenario and seed: {floor[0]:.3f} at {floor[1]} "
        f"(bar >= {BAR_FLOOR}: {'PASS' if floor[0] >= BAR_FLOOR else 'FAIL'}); {under} of {cells} cells "
        f"under {BAR_FLOOR}",
        f"- imu+flow ID switches per scenario, mean over seeds: {len(over)} of {len(mean_idsw)} "
        f"scenarios over {BAR_IDSW} (bar <= {BAR_IDSW} on each: {'PASS' if not over else 'FAIL'})"
        + "".join(f"; {k} {mean_idsw[k]:.1f}" for k in over),
    ]
    if noise_px > 0:
        data["noise_cells_under_floor"] = noise_under
        verdict.insert(
            2,
            f"  (the comparison's own noise: with only {noise_px:g} px of random translation added to "
            f"each frame's homography, {noise_under} of {cells} cells fall under {BAR_FLOOR} of the "
            "imu+flow replay)",
        )
    data["cells_under_floor"] = under
    if "replay_ratio_per_seed" in data:
        verdict.insert(
            1,
            "  (each seed's SITL-attitude scenarios of every group together: "
            + ", ".join(f"seed {k} {r:.2f}" for k, r in data["replay_ratio_per_seed"].items())
            + ")",
        )
    md = (
        "## Ego-motion bar (tracker replays of recorded runs; cells: HOTA none/imu+flow (ratio))\n\n"
        + "\n\n".join(parts)
        + "\n\n"
        + "\n".join(verdict)
    )
    return data, md
