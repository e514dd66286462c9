"""``eyeinsky sim list|render|autopilot``: the procedural scenario simulator and the fake autopilot."""

from __future__ import annotations

import argparse
import importlib
import json
import re
import sys

from app.errors import ConfigError, InputError

MODALITY_CHOICES = ("rgb", "thermal", "pseudo_ir")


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
    from sim_fixtures.scenario import describe_suite

    for name, desc in describe_suite():
        print(f"{name:4s} {desc}")
    return 0


def _render(args: argparse.Namespace) -> int:
    from sim_fixtures.export import render_to_dir
    from sim_fixtures.scenario import SUITE_DEFAULT, get_scenario

    width, height = _parse_size(args.size)
    mods = _parse_modalities(args.modalities)
    if args.scenario:
        names = [n.strip().upper() for n in args.scenario.split(",") if n.strip()]
        bad = [n for n in names if n not in SUITE_DEFAULT]
        if bad or not names:
            raise ConfigError(
                f"--scenario: unknown scenario {','.join(bad) or args.scenario!r}; "
                f"choose from {', '.join(SUITE_DEFAULT)}"
            )
    elif args.suite == "default":
        names = list(SUITE_DEFAULT)
    else:
        raise ConfigError(f"--suite: unknown suite {args.suite!r}; the only suite is 'default'")
    if args.duration is not None and not (0 < args.duration <= 3600):
        raise ConfigError(f"--duration must be in (0, 3600] seconds, got {args.duration}")
    if not (0.02 < args.hfov < 3.0):
        raise ConfigError(f"--hfov must be in (0.02, 3.0) rad, got {args.hfov}")
    from pathlib import Path

    out = Path(args.out)
    if out.exists() and not out.is_dir():
        raise InputError(f"--out {out} exists and is not a directory")
    summaries = []
    for name in names:
        try:
            sc = get_scenario(
                name, seed=args.seed, width=width, height=height, hfov=args.hfov, duration_s=args.duration
            )
        except ValueError as exc:
            raise ConfigError(str(exc)) from None
        s = render_to_dir(sc, out / name, mods, telemetry_hz=args.telemetry_hz)
        summaries.append(s)
        print(
            f"{name}: {s['frames']} frames, {s['objects']} boxes, {s['fps_rendered']} frames/s"
            f" -> {out / name}",
            file=sys.stderr,
        )
    with open(out / "suite.json", "w") as fh:
        json.dump(
            {"seed": args.seed, "size": [width, height], "hfov": args.hfov, "scenarios": summaries},
            fh,
            indent=1,
        )
    return 0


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

    pl = ssub.add_parser("list", help="list the scenarios of the default suite")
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
