"""``eyeinsky sim list|render|autopilot``: the procedural scenario simulator and the fake autopilot."""

from __future__ import annotations

import argparse
import importlib
import json
import math
import re
import sys

from app.errors import ConfigError, InputError

MODALITY_CHOICES = ("rgb", "thermal", "pseudo_ir")
MAX_TELEMETRY_HZ = 1000.0  # well above any autopilot stream; bounds telemetry.csv size and time


def _parse_size(text: str) -> tuple[int, int]:
    m = re.fullmatch(r"\s*(\d+)\s*[xX]\s*(\d+)\s*", text or "")
    if not m:
        raise ConfigError(f"--size must look like WIDTHxHEIGHT (e.g. 360x360), got {text!r}")
    w, h = int(m.group(1)), int(m.group(2))
    if not (16 <= w <= 8192 and 16 <= h <= 8192):
        raise ConfigError(f"--size must be between 16x16 and 8192x8192, got {text!r}")
    return w, h


def _parse_modalities(text: str) -> tuple[str, ...]:
    mods = tuple(m.strip() for m in (text or "").split(",") if m.strip())
    bad = [m for m in mods if m not in MODALITY_CHOICES]
    if not mods or bad:
        raise ConfigError(f"--modalities must be a comma list of {', '.join(MODALITY_CHOICES)}, got {text!r}")
    return mods


def _list(args: argparse.Namespace) -> int:
    from sim_fixtures.scenario import describe_table

    rows = describe_table()  # from sim_fixtures/scenarios.yaml (+ $EYEINSKY_SCENARIOS)
    cols = ("name", "suite", "camera", "targets", "thesis")
    width = {c: max(len(c), *(len(r[c]) for r in rows)) for c in cols}
    print("  ".join(c.ljust(width[c]) for c in cols) + "  description")
    for r in rows:
        print("  ".join(r[c].ljust(width[c]) for c in cols) + "  " + r["description"])
    return 0


def _render(args: argparse.Namespace) -> int:
    from sim_fixtures.scenario import ALL_SCENARIOS, SUITE_DEFAULT, get_scenario

    width, height = _parse_size(args.size)
    mods = _parse_modalities(args.modalities)
    if args.scenario:
        names = [n.strip().upper() for n in args.scenario.split(",") if n.strip()]
        bad = [n for n in names if n not in ALL_SCENARIOS]
        if bad or not names:
            raise ConfigError(
                f"--scenario: unknown scenario {','.join(bad) or args.scenario!r}; "
                f"choose from {', '.join(ALL_SCENARIOS)}"
            )
    elif args.suite == "default":
        names = list(SUITE_DEFAULT)
    else:
        raise ConfigError(f"--suite: unknown suite {args.suite!r}; the only suite is 'default'")
    if args.duration is not None and not (0 < args.duration <= 3600):
        raise ConfigError(f"--duration must be in (0, 3600] seconds, got {args.duration}")
    if not (0.02 < args.hfov < 3.0):
        raise ConfigError(f"--hfov must be in (0.02, 3.0) rad, got {args.hfov}")
    # Checked before any rendering: a bad rate or seed used to fail only after minutes of video
    # work (or never finish, for a huge rate), leaving a half-written scenario folder behind.
    if not (math.isfinite(args.telemetry_hz) and 0 < args.telemetry_hz <= MAX_TELEMETRY_HZ):
        raise ConfigError(f"--telemetry-hz must be in (0, {MAX_TELEMETRY_HZ:g}] Hz, got {args.telemetry_hz}")
    if args.seed < 0:  # numpy's SeedSequence rejects negative seeds
        raise ConfigError(f"--seed must be >= 0, got {args.seed}")
    from pathlib import Path

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} exists and is not a directory")
    degr = _degradation_overrides(args)
    jobs = int(args.jobs)
    if jobs < 1:
        raise ConfigError(f"--jobs must be >= 1, got {jobs}")
    tasks = [
        (
            name,
            args.seed,
            width,
            height,
            args.hfov,
            args.duration,
            degr,
            str(out / name),
            mods,
            args.telemetry_hz,
        )
        for name in names
    ]
    # Validate every scenario up front so a bad argument fails before any rendering.
    for name, *_ in tasks:
        try:
            get_scenario(
                name, seed=args.seed, width=width, height=height, hfov=args.hfov, duration_s=args.duration
            )
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
    summaries = []
    if jobs == 1:
        results = map(_render_one, tasks)
    else:
        import multiprocessing as mp

        # Workers ignore SIGINT: Ctrl-C reaches the whole process group, and only the parent
        # should react (one "interrupted" line) instead of every worker printing a traceback.
        pool = mp.get_context("spawn").Pool(min(jobs, len(tasks)), initializer=_ignore_sigint)
        results = pool.imap(_render_one, tasks)
    try:
        for s in results:
            summaries.append(s)
            print(
                f"{s['name']}: {s['frames']} frames, {s['objects']} boxes, {s['fps_rendered']} frames/s"
                f" -> {out / s['name']}",
                file=sys.stderr,
            )
    except BaseException:
        if jobs > 1:
            pool.terminate()  # stop the other renders now rather than finishing them
            # Killed workers skip their own clean-up: drop their temporary (never final) files.
            for task in tasks:
                for tmp in Path(task[7]).glob("**/.*.partial.*"):
                    tmp.unlink(missing_ok=True)
        raise
    if jobs > 1:
        pool.close()
        pool.join()
    # Temporary name + rename: an interrupted write never leaves a truncated suite.json.
    tmp = out / ".suite.json.tmp"
    with open(tmp, "w") as fh:
        json.dump(
            {"seed": args.seed, "size": [width, height], "hfov": args.hfov, "scenarios": summaries},
            fh,
            indent=1,
        )
    tmp.replace(out / "suite.json")
    return 0


def _ignore_sigint() -> None:
    """Pool initializer: leave Ctrl-C handling to the parent process."""
    import signal

    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _render_one(task: tuple) -> dict:
    """Render one scenario to its directory (also the unit of work of ``--jobs``)."""
    from sim_fixtures.export import render_to_dir
    from sim_fixtures.scenario import get_scenario

    name, seed, width, height, hfov, duration, degr, out_dir, mods, tel_hz = task
    sc = get_scenario(name, seed=seed, width=width, height=height, hfov=hfov, duration_s=duration)
    if degr:
        import dataclasses

        sc.degradations = dataclasses.replace(sc.degradations, **degr)
        sc.degradations.validate()
    return render_to_dir(sc, out_dir, mods, telemetry_hz=tel_hz)


DEGRADATION_FLAGS = {
    "noise": "noise_sigma",
    "motion_blur": "motion_blur_s",
    "jpeg": "jpeg_quality",
    "exposure": "exposure_amp",
    "rolling_shutter": "rolling_shutter_s",
}


def _degradation_overrides(args: argparse.Namespace) -> dict:
    """Degradation fields set on the command line (validated), overriding each scenario's defaults."""
    from sim_fixtures.sensor import Degradations

    out = {}
    for flag, field in DEGRADATION_FLAGS.items():
        v = getattr(args, flag, None)
        if v is not None:
            out[field] = int(v) if field == "jpeg_quality" else float(v)
    try:
        Degradations(**out).validate()
    except ValueError as exc:
        bad = next((f for f, fld in DEGRADATION_FLAGS.items() if fld in str(exc)), "degradation")
        raise ConfigError(f"--{bad.replace('_', '-')}: {exc}") from None
    return out


AUTOPILOT_MODULE = "sim_fixtures.fake_autopilot"


def _autopilot(args: argparse.Namespace) -> int:
    try:
        mod = importlib.import_module(AUTOPILOT_MODULE)
    except ModuleNotFoundError as exc:
        if exc.name == AUTOPILOT_MODULE:
            raise ConfigError(
                f"the fake autopilot ({AUTOPILOT_MODULE}) is not installed in this build"
            ) from None
        raise
    return int(mod.run_from_args(args) or 0)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``sim`` subcommand with ``list``, ``render`` and ``autopilot``."""
    p = sub.add_parser("sim", help="render simulated scenarios (RGB, thermal, pseudo-IR, GT, telemetry)")
    ssub = p.add_subparsers(dest="sim_command", metavar="SIMCOMMAND")
    p.set_defaults(func=lambda a: (p.print_help(), 2)[1])

    pl = ssub.add_parser("list", help="list the scenarios (sim_fixtures/scenarios.yaml)")
    pl.set_defaults(func=_list)

    pr = ssub.add_parser("render", help="render scenarios to videos + MOT ground truth + telemetry")
    pr.add_argument("--suite", default="default", help="scenario suite to render (default: default)")
    pr.add_argument("--scenario", help="render only these scenarios (comma list, e.g. M2 or S1,S7)")
    pr.add_argument("--out", required=True, help="output directory (one sub-directory per scenario)")
    pr.add_argument("--duration", type=float, default=None, help="seconds per scenario (default: its own)")
    pr.add_argument(
        "--modalities", default="rgb,thermal,pseudo_ir", help="comma list of rgb,thermal,pseudo_ir"
    )
    pr.add_argument("--size", default="360x360", help="WIDTHxHEIGHT in pixels (default 360x360)")
    pr.add_argument("--hfov", type=float, default=0.6, help="horizontal field of view in rad (default 0.6)")
    pr.add_argument("--seed", type=int, default=0, help="random seed (same seed, same frames)")
    pr.add_argument("--telemetry-hz", type=float, default=50.0, help="telemetry.csv rate (default 50)")
    pr.add_argument("--jobs", type=int, default=1, help="render this many scenarios in parallel processes")
    g = pr.add_argument_group("degradations (override the scenario defaults)")
    g.add_argument("--noise", type=float, help="Gaussian noise sigma in grey levels")
    g.add_argument("--motion-blur", type=float, help="exposure time in s for camera-motion blur (0 off)")
    g.add_argument("--jpeg", type=int, help="JPEG re-encode quality 1..100 (0 off): codec block artefacts")
    g.add_argument("--exposure", type=float, help="relative amplitude of slow exposure changes (0 off)")
    g.add_argument("--rolling-shutter", type=float, help="sensor read-out time in s (0 off)")
    pr.set_defaults(func=_render)

    pa = ssub.add_parser(
        "autopilot", help="fake ArduPilot speaking MAVLink, replaying a scenario's telemetry"
    )
    try:
        mod = importlib.import_module(AUTOPILOT_MODULE)
    except ModuleNotFoundError as exc:
        if exc.name != AUTOPILOT_MODULE:
            raise
        mod = None
    if mod is not None and hasattr(mod, "add_arguments"):
        mod.add_arguments(pa)
    else:  # accept anything so the missing module is reported clearly instead of an argparse error
        pa.add_argument("rest", nargs=argparse.REMAINDER, help=argparse.SUPPRESS)
    pa.set_defaults(func=_autopilot)
