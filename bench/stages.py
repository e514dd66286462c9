"""Per-stage latency and end-to-end rate of the real pipeline at several frame sizes.

Frames are rendered before timing (the simulator is not part of the pipeline). Each size runs
the full loop with the file and video sinks of an offline run into a temporary directory, so
``frame`` latency (stages + handing the result to the sinks) and the wall-clock rate are what
``eyeinsky run`` gets.
"""

from __future__ import annotations

import tempfile
import time
from pathlib import Path
from typing import Any

from app.config import AppConfig
from app.runtime.build import build_pipeline, build_sinks
from app.runtime.cpu_steal import STEAL_WARN, cpu_times, steal_note, steal_share
from app.runtime.load_shedding import LoadShedder
from app.runtime.loop import run_loop
from app.runtime.stats import latency_stats
from app.sinks.base import RunContext
from app.sources.memory import prerender_sim
from bench.common import md_table
from common.errors import ConfigError
from perception.detection.cpu_features import has_int8_dot_product

SIZES = ((360, 360), (640, 512), (1280, 720))
STAGE_KEYS = ("egomotion", "detect", "track", "classify", "geometry", "total", "sinks", "frame")


def parse_sizes(text: str) -> tuple[tuple[int, int], ...]:
    """``"360x360,640x512"`` -> ((360, 360), (640, 512)); ConfigError naming the bad entry."""
    out = []
    for part in text.split(","):
        w, _, h = part.strip().lower().partition("x")
        if not (w.isdigit() and h.isdigit()):
            raise ConfigError(f"--sizes: expected WIDTHxHEIGHT, got {part.strip()!r}")
        out.append((int(w), int(h)))
    return tuple(out)


def bench_size(
    cfg: AppConfig,
    width: int,
    height: int,
    frames: int,
    scenario: str,
    modality: str,
    warmup: int = 10,
    live_fps: float | None = None,
) -> dict[str, Any]:
    """Time ``frames`` frames of ``scenario`` at ``width`` x ``height`` (first ``warmup`` excluded);
    with ``live_fps``, as a live camera of that rate is run (the load shedder holds its interval)."""
    src = prerender_sim(scenario, modality, width=width, height=height, frames=frames + warmup)
    pipeline = build_pipeline(cfg, src.info.modality)
    shedder = None
    if live_fps and cfg.runtime.shed_load:
        shedder = LoadShedder.for_source(pipeline.detector, live_fps)
    model_file = getattr(pipeline.detector, "path", None)
    with tempfile.TemporaryDirectory(prefix="eyeinsky-bench-") as tmp:
        sinks = build_sinks(cfg, Path(tmp), live=False)
        ctx = RunContext(
            out_dir=Path(tmp),
            modality=src.info.modality,
            intrinsics=src.info.intrinsics,
            fps=src.info.fps,
            simulated=True,
            source=src.info.name,
        )
        for s in sinks:
            s.open(ctx)
        try:
            t0, c0, host0 = time.perf_counter(), time.process_time(), cpu_times()
            stats = run_loop(src, pipeline, sinks, shedder=shedder)
        finally:
            pipeline.close()
            for s in sinks:
                s.close()
            wall_incl_close = time.perf_counter() - t0
            cpu_s = time.process_time() - c0
            steal = steal_share(host0, cpu_times())
    timed = {k: v[warmup:] for k, v in stats.timings.items()}
    per_stage = {k: latency_stats(timed[k]) for k in STAGE_KEYS if k in timed}
    n = len(timed.get("frame", []))
    frame_p50 = per_stage["frame"]["p50"]
    return {
        "size": f"{width}x{height}",
        "frames": n,
        "stages_ms": per_stage,
        "fps_median": 1000.0 / frame_p50 if frame_p50 > 0 else 0.0,
        "fps_wall": stats.frames / wall_incl_close,
        "latency_p50_ms": frame_p50,
        "latency_p99_ms": per_stage["frame"]["p99"],
        # CPU seconds of every thread per frame (x1000): what the work costs, whatever else shares the machine
        "cpu_ms_per_frame": 1e3 * cpu_s / stats.frames,
        # share of the machine's CPU time the hypervisor gave to other guests meanwhile (None: unknown)
        "cpu_steal": steal,
        "cues": dict(stats.cues),
        # the detector file the pipeline loaded (the precision.json pick for this CPU and camera)
        "detector_file": None if model_file is None else Path(model_file).name,
        "load_shedding": None if shedder is None else shedder.report(),
    }


def run(
    cfg: AppConfig,
    frames: int = 150,
    scenario: str = "M2",
    modality: str = "rgb",
    sizes=SIZES,
    co_load_n: int = 0,
    co_load_encoder: bool = False,
    live_fps: float | None = None,
) -> tuple[dict[str, Any], str]:
    """All sizes; returns the result dict and its markdown.

    ``co_load_n`` busy ``nice -n 15`` processes (and with ``co_load_encoder`` an H.264 encoder of the
    frame size at 30 fps) run beside each size's measurement (``bench/co_load.py``). ``live_fps``
    runs the frames as a live camera of that rate would be run (``runtime.shed_load``).
    """
    from bench.co_load import co_load

    results, company = [], []
    for w, h in sizes:
        with co_load(co_load_n, (w, h, 30.0) if co_load_encoder else None) as what:
            results.append(bench_size(cfg, w, h, frames, scenario, modality, live_fps=live_fps))
        company = what
    rows = []
    for r in results:
        for k, st in r["stages_ms"].items():
            rows.append([r["size"], k, st["mean"], st["p50"], st["p99"]])
    alone = "alone" if not company else "with company: " + ", ".join(company)
    md = [
        f"## Per-stage latency (sim:{scenario}, {modality}, {frames} timed frames per size, {alone})",
        "",
        md_table(["size", "stage", "mean ms", "p50 ms", "p99 ms"], rows),
        "",
        "## End to end (stages + sinks; fps_median = 1000 / median frame latency)",
        "",
        md_table(
            [
                "size",
                "fps median",
                "fps wall",
                "latency p50 ms",
                "latency p99 ms",
                "CPU ms/frame",
                "CPU steal %",
                "bar (360x360)",
            ],
            [
                [
                    r["size"],
                    r["fps_median"],
                    r["fps_wall"],
                    r["latency_p50_ms"],
                    r["latency_p99_ms"],
                    r["cpu_ms_per_frame"],
                    None if r["cpu_steal"] is None else 100.0 * r["cpu_steal"],
                    _bar(r) if r["size"] == "360x360" else "",
                ]
                for r in results
            ],
        ),
    ]
    shed = [(r["size"], r["load_shedding"]) for r in results if r.get("load_shedding")]
    if shed:
        md += [""] + [
            f"As a live {live_fps:g} fps camera at {size}: the detector's mirrored pass was off for "
            f"{ls['frames_without_flip_pass']} frames, shed {ls['times_shed']} times (runtime.shed_load)."
            for size, ls in shed
        ]
    elif live_fps:
        md += ["", f"As a live {live_fps:g} fps camera: nothing to shed (no mirrored pass configured)."]
    files = sorted({r["detector_file"] for r in results if r.get("detector_file")})
    if files:
        why = "the config's model, or the twin precision.json picks for this CPU and camera"
        md += ["", f"Detector loaded: {', '.join(files)} ({why})."]
    bars = _company_bars(results, cfg.profile.name, bool(company))
    if bars:
        md += ["", *bars]
    hint = _slow_cpu_hint(results, has_int8_dot_product())
    if hint:
        md += ["", hint]
    data = {
        "scenario": scenario,
        "modality": modality,
        "co_load": company,
        "live_fps": live_fps,
        "results": results,
    }
    return data, "\n".join(md)


# The latency a companion computer must keep with company (two busy niced processes and the stream
# encoder), per profile and the frame size it is judged at: (size, fps median at least, p99 at most).
COMPANY_BARS = {"sim": ("360x360", 80.0, 25.0), "real": ("640x512", 30.0, 50.0)}


def _company_bars(results: list[dict[str, Any]], profile: str, with_company: bool) -> list[str]:
    """The profile's bar with company, PASS/FAIL for its frame size ([] when no row is of that size)."""
    if profile not in COMPANY_BARS:
        return []
    size, fps, p99 = COMPANY_BARS[profile]
    where = (
        "with company"
        if with_company
        else "alone (the bar is for a run with company: --co-load 2 --co-load-encoder)"
    )
    out = []
    for r in results:
        if r["size"] != size:
            continue
        ok = r["fps_median"] >= fps and r["latency_p99_ms"] <= p99
        got = f"{r['fps_median']:.1f} fps, p99 {r['latency_p99_ms']:.1f} ms"
        out.append(
            f"Bar of the {profile} profile at {size} with company (>= {fps:g} fps median, "
            f"p99 <= {p99:g} ms): {'PASS' if ok else 'FAIL'} ({got}, {where})."
        )
    return out


def _slow_cpu_hint(results: list[dict[str, Any]], int8_dot: bool | None) -> str:
    """What to try when the 360x360 bar fails on a CPU without 8-bit dot products ("" otherwise)."""
    failed = any(r["size"] == "360x360" and not _meets_bar(r) for r in results)
    if not failed or int8_dot is not False:
        return ""
    return (
        "This CPU has no 8-bit dot-product instructions (VNNI/AMX): its int8 kernels are several "
        "times slower than where the bars were set, and some models run fp32 here "
        "(models/detector/precision.json). configs/examples/cpu_without_vnni.yaml (detector at "
        "0.75 scale, lighter flow and classification) ran at 31-34 fps, p99 40-44 ms on such a Xeon "
        "for 1.2 HOTA points of the RGB suite (docs/decisions.md)."
    )


def _meets_bar(r: dict[str, Any]) -> bool:
    return r["fps_median"] >= 30.0 and r["latency_p99_ms"] <= 50.0


def _bar(r: dict[str, Any]) -> str:
    verdict = ("PASS" if _meets_bar(r) else "FAIL") + " (>= 30 fps median, p99 <= 50 ms)"
    steal = r.get("cpu_steal")
    if steal is not None and steal > STEAL_WARN:
        verdict += f"; {steal_note(steal)}: the host was busy, re-run when it is quiet"
    return verdict
