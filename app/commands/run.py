"""``eyeinsky run``: the pipeline on a video, camera, stream or simulated scenario, writing ./runs/<time>/."""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path
from typing import Any

from app.config import load_app_config, resolve_repo_path


def cli_overrides(args: argparse.Namespace) -> dict[str, Any]:
    """The config keys the command-line flags set (they win over ``--config`` and the defaults)."""
    o: dict[str, Any] = {"source": {}, "outputs": {}, "runtime": {}}
    if args.source is not None:
        o["source"]["spec"] = args.source
    if args.modality is not None:
        o["source"]["modality"] = args.modality
    if args.telemetry is not None:
        o["source"]["telemetry"] = args.telemetry
    if args.duration is not None:
        o["source"]["sim_duration_s"] = args.duration
    if args.mavlink is not None:
        o["mavlink"] = {"url": args.mavlink}
    if getattr(args, "mavlink_gcs", None) is not None:
        o.setdefault("mavlink", {})["gcs_url"] = args.mavlink_gcs
    if args.zenoh:
        o["zenoh"] = {"enabled": True}
    if args.stream is not None:
        o["stream"] = {"enabled": args.stream}
    fox: dict[str, bool] = {}
    if args.foxglove:
        fox["websocket"] = True
    if args.no_mcap:
        fox["mcap"] = False
    if fox:
        o["foxglove"] = fox
    if args.no_video:
        o["outputs"]["video"] = False
    if args.max_frames is not None:
        o["runtime"]["max_frames"] = args.max_frames
    if args.no_progress:
        o["runtime"]["progress"] = False
    return {k: v for k, v in o.items() if v}


def default_out_dir(parent: str) -> Path:
    """``<parent>/<UTC time>/`` (parent relative to the working directory), unique within the second."""
    base = Path(parent) / time.strftime("%Y%m%d-%H%M%S", time.gmtime())
    out, n = base, 1
    while out.exists():
        out, n = base.with_name(f"{base.name}-{n}"), n + 1
    return out


def _run(args: argparse.Namespace) -> int:
    from app.runtime.loop import PIPELINE_FAILED
    from app.runtime.session import run_session
    from app.runtime.stats import format_summary_table

    cfg = load_app_config(args.config, cli_overrides(args), profile=args.profile)
    if args.print_config or args.explain:
        import yaml

        from common.redaction import redact

        print(f"# profile: {cfg.profile.name} ({cfg.profile.reason})")
        if args.explain:
            from app.config_explain import explain_yaml

            print(explain_yaml(cfg), end="")
            return 0
        print(yaml.safe_dump(redact(cfg.model_dump(mode="json")), sort_keys=False), end="")
        return 0
    out_dir = Path(args.out) if args.out else default_out_dir(cfg.outputs.dir)
    if args.out and out_dir.is_dir() and any(out_dir.iterdir()) and not args.force:
        # A crashed run's outputs are evidence; overwriting them silently loses it.
        print(
            f"eyeinsky run: error: --out {out_dir} already holds a run (its files would be overwritten); "
            "give another directory, leave --out out for a new runs/<time>/, or add --force",
            file=sys.stderr,
        )
        return 2
    from app.sinks.stream_sink import stream_hint
    from common.redaction import redact_text

    print(f"eyeinsky run: {redact_text(cfg.source.spec)} -> {out_dir}")
    print(f"profile: {cfg.profile.name} ({cfg.profile.reason})")
    hint = stream_hint(cfg.stream, cfg.source.spec, str(out_dir))
    if hint:
        print(hint)
    summary = run_session(cfg, out_dir, announce=print)
    print(format_summary_table(summary))
    print(f"outputs in {out_dir}")
    if summary.get("stopped_by") == PIPELINE_FAILED:
        print(f"eyeinsky run: error: {summary['error']}", file=sys.stderr)
        return 1
    if summary.get("stopped_by") == "SIGINT":
        # Ctrl-C: the shell's convention (128 + SIGINT), so a script looping over runs stops too. SIGTERM
        # is a service manager's ordinary stop and stays a success.
        return 130
    return 0


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``run`` subcommand."""
    p = sub.add_parser(
        "run",
        help="run the pipeline (default: a short simulated scenario) -> runs/<time>/",
        description="Detect, track and classify airborne objects. With no arguments runs the "
        "default simulated scenario with the shipped models.",
    )
    p.add_argument(
        "--source",
        help="video file | camera index | rtsp/http url | GStreamer pipeline | "
        "sim:<scenario> (default from the config: sim:M2)",
    )
    p.add_argument("--modality", choices=("rgb", "ir"), help="camera modality (selects models)")
    p.add_argument(
        "--telemetry",
        help="telemetry.csv (docs/INTERFACES.md) or the flight's MAVLink .tlog beside a recorded video "
        "(source.telemetry_offset_s: the telemetry time at the video's first frame)",
    )
    p.add_argument("--config", help=f"YAML deep-merged over {resolve_repo_path('configs/default.yaml')}")
    p.add_argument(
        "--profile",
        metavar="NAME",
        help="overlay from configs/profiles/ over the defaults (default: sim for a sim: source, else real)",
    )
    p.add_argument("--mavlink", metavar="URL", help="autopilot link, e.g. udpin:127.0.0.1:14551")
    p.add_argument(
        "--mavlink-gcs",
        metavar="URL",
        help="second MAVLink endpoint straight to the ground station for ADSB_VEHICLE, which ArduPilot "
        "does not forward, e.g. udpout:127.0.0.1:14550 (docs/SITL.md)",
    )
    p.add_argument("--zenoh", action="store_true", help="publish results on Zenoh (loopback by default)")
    p.add_argument(
        "--stream",
        dest="stream",
        action="store_true",
        default=None,
        help="send the annotated video as RTP/UDP H.264 (default for live and simulated sources; "
        "video files are then paced at their frame rate); stream.host/port, 127.0.0.1:5600 by default",
    )
    p.add_argument("--no-stream", dest="stream", action="store_false", help="no live video stream")
    p.add_argument(
        "--foxglove", action="store_true", help="serve a Foxglove WebSocket live view (127.0.0.1:8765)"
    )
    p.add_argument("--no-mcap", action="store_true", help="do not write run.mcap")
    p.add_argument("--out", help="output directory (default: runs/<UTC time>/)")
    p.add_argument("--force", action="store_true", help="write into an --out directory that is not empty")
    p.add_argument("--max-frames", type=int, help="stop after this many frames")
    p.add_argument("--duration", type=float, help="length of a simulated scenario in seconds")
    p.add_argument("--no-video", action="store_true", help="skip the annotated video")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument(
        "--print-config",
        action="store_true",
        help="print the resolved configuration (every stage's values) as YAML and exit",
    )
    p.add_argument(
        "--explain",
        action="store_true",
        help="print the resolved configuration with each key's description as a comment and exit",
    )
    p.set_defaults(func=_run)
