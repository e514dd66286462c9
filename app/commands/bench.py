"""``eyeinsky bench stages|targets|accuracy|ablation|sinks|models|real|all``: printed tables and files."""

from __future__ import annotations

import argparse
from pathlib import Path

from app.commands.argtypes import number, seed_list
from app.config import load_app_config

WHAT = (
    "stages",
    "targets",
    "accuracy",
    "ablation",
    "sinks",
    "models",
    "stream",
)  # "all"; "real" needs the dataset


def _run(args: argparse.Namespace) -> int:
    if args.what == "report":
        return _report(args)
    from bench.common import DEFAULT_OUT, load_average, machine, write_result

    if args.what == "trackers":  # replays recordings: no config, no pipeline
        from bench import trackers

        if not args.recordings:
            print("error: bench trackers needs --recordings FILE[,FILE...] (bench.tracker_replay record)")
            return 1
        return trackers.main([*args.recordings.split(","), "--peers", args.peers, *_sets(args.set)])
    attitude_errors = _attitude_errors(args)  # before any work: a bad flag is a one-line error
    overrides: dict = {"runtime": {"progress": False}}
    if args.fps is not None:
        overrides["source"] = {"fps": args.fps}
    profile = args.profile or ("real" if args.what == "real" else None)
    cfg = load_app_config(args.config, overrides, profile=profile)
    print(f"profile: {cfg.profile.name} ({cfg.profile.reason})")
    out = Path(args.out) if args.out else DEFAULT_OUT
    scenarios = [s.strip() for s in args.scenarios.split(",")] if args.scenarios else None
    duration = args.duration if args.duration and args.duration > 0 else None
    todo = WHAT if args.what == "all" else (args.what,)
    print(f"machine: {machine()}; {load_average()}")
    for what in todo:
        if what == "stages":
            from bench import stages

            sizes = stages.parse_sizes(args.sizes) if args.sizes else stages.SIZES
            data, md = stages.run(
                cfg,
                frames=args.frames,
                sizes=sizes,
                modality=args.modality,
                co_load_n=args.co_load,
                co_load_encoder=args.co_load_encoder,
                live_fps=args.live_fps,
            )
        elif what == "targets":
            from bench import targets

            data, md = targets.run(cfg, frames=args.frames)
        elif what == "accuracy":
            from bench import accuracy

            mods = tuple(m.strip() for m in args.modalities.split(",")) if args.modalities else None
            bad = [m for m in mods or () if m not in accuracy.MODALITIES]
            if bad:
                from app.errors import ConfigError

                known = ", ".join(accuracy.MODALITIES)
                raise ConfigError(f"--modalities: unknown {bad}; choose from {known}")
            data, md = accuracy.run(
                cfg,
                out,
                scenarios=scenarios,
                duration_s=duration,
                seed=args.seed,
                **({"modalities": mods} if mods else {}),
            )
        elif what == "real":
            from bench import real_clips

            data, md = real_clips.run(
                cfg,
                duration_s=duration,
                limit=args.limit,
                jpeg_quality=args.jpeg_quality,
                h264_kbps=args.h264_kbps,
            )
        elif what == "ablation":
            from bench import ablation

            if args.recordings:  # the bar from recorded runs (bench.tracker_replay record)
                data, md = ablation.run_replays(Path(args.recordings), args.seeds, args.set, args.noise_px)
            else:
                data, md = ablation.run(
                    cfg,
                    scenarios=scenarios,
                    duration_s=duration,
                    attitude_errors=attitude_errors,
                    seed=args.seed,
                )
        elif what == "models":
            from bench import models

            data, md = models.run(cfg, runs=args.frames)
        elif what == "stream":
            from bench import stream
            from bench.stages import parse_sizes

            sizes = parse_sizes(args.sizes) if args.sizes else stream.SIZES
            data, md = stream.run(frames=args.frames, sizes=sizes, cfg=cfg)
        else:
            from bench import sinks

            data, md = sinks.run(frames=args.frames)
        paths = write_result(out, what, data, md)
        print(md if what not in ("accuracy",) else md.split("\n\n## Sim suite, ")[0])
        print(f"-> {paths['markdown']}, {paths['json']}\n")
    return 0


def _report(args: argparse.Namespace) -> int:
    """docs/RESULTS.md + plots (and the README's results table) from the JSON in docs/results/."""
    from bench import report

    results = Path(args.results) if args.results else report.RESULTS_DIR
    target = Path(args.out) if args.out else report.REPORT
    readme = report.README if args.out is None else None  # a report elsewhere leaves the README alone
    for path in report.render(results, target, readme):
        print(f"-> {path}")
    return 0


def _attitude_errors(args: argparse.Namespace):
    """The ablation's ``--attitude-*`` flags as :class:`AttitudeErrors` (None when all are 0).

    Checked against the same bounds as the config keys ``source.sim_attitude_*``, so a value one of
    them refuses is refused by the other with the same reason.
    """
    from pydantic import ValidationError

    from app.config import SourceConfig
    from app.errors import ConfigError
    from sim_fixtures.sensor import AttitudeErrors

    flags = {
        "sim_attitude_latency_s": ("--attitude-latency-ms", args.attitude_latency_ms / 1000.0),
        "sim_attitude_rate_hz": ("--attitude-rate-hz", args.attitude_rate_hz),
        "sim_attitude_noise_deg": ("--attitude-noise-deg", args.attitude_noise_deg),
    }
    for key, (flag, value) in flags.items():
        try:
            SourceConfig(**{key: value})
        except ValidationError as exc:
            given, why = getattr(args, flag[2:].replace("-", "_")), exc.errors()[0]["msg"]
            raise ConfigError(f"{flag} {given}: as source.{key} = {value}: {why}") from None
    e = AttitudeErrors(*(v for _, v in flags.values()))
    return None if e.exact else e


def _sets(settings: list[str]) -> list[str]:
    """``--set`` overrides as bench.trackers' arguments."""
    return [a for kv in settings for a in ("--set", kv)]


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``bench`` subcommand."""
    p = sub.add_parser(
        "bench",
        help="latency, scaling, accuracy, ego-motion ablation, sink and per-model ONNX latency benchmarks",
    )
    p.add_argument(
        "what",
        choices=(*WHAT, "real", "trackers", "all", "report"),
        help="which benchmark (all: every one but real; real: the real validation clips; report: "
        "regenerate docs/RESULTS.md from the JSON in docs/results/)",
    )
    p.add_argument("--results", help="report: folder of the benchmarks' JSON (default docs/results)")
    p.add_argument("--config", help="app config YAML merged over configs/default.yaml and the profile")
    p.add_argument(
        "--profile",
        metavar="NAME",
        help="overlay from configs/profiles/ (default: sim, the simulated frames the benchmarks "
        "render; real for bench real)",
    )
    p.add_argument(
        "--out", help="directory for the markdown/JSON results (default runs/bench; report: the .md file)"
    )
    p.add_argument(
        "--frames",
        type=number(1, 1_000_000, integer=True),
        default=150,
        help="timed frames per case (stages, targets, sinks; models: timed calls per row)",
    )
    p.add_argument(
        "--duration",
        type=number(0, 3600),
        default=10.0,
        help="seconds per scenario or real clip (accuracy, ablation, real; default 10; 0: the "
        "full scenarios / clips)",
    )
    p.add_argument(
        "--limit",
        type=number(0, integer=True),
        default=0,
        help="real: at most this many clips per sensor (0: all)",
    )
    p.add_argument(
        "--jpeg-quality",
        type=number(1, 100, integer=True),
        default=None,
        help="real: JPEG-compress every frame at this quality first, as an MJPEG camera stream delivers it",
    )
    p.add_argument(
        "--h264-kbps",
        type=number(1, 100000, integer=True),
        default=None,
        help="real: pass every frame through a live H.264 encoder at this bitrate first, as an RTP/RTSP "
        "camera stream delivers it",
    )
    p.add_argument("--sizes", help="WxH,WxH... frame sizes (stages; default 360x360,640x512,1280x720)")
    p.add_argument(
        "--modality",
        choices=("rgb", "ir"),
        default="rgb",
        help="stages: the camera (ir: the simulator's thermal image)",
    )
    p.add_argument(
        "--co-load",
        type=number(0, 64, integer=True),
        default=0,
        help="stages: run this many busy `nice -n 15` processes beside the measurement",
    )
    p.add_argument(
        "--co-load-encoder",
        action="store_true",
        help="stages: also run an H.264 encoder (PyAV libx264, 30 fps, the frame size) beside it",
    )
    p.add_argument(
        "--live-fps",
        type=number(1, 1000),
        default=None,
        help="stages: run the frames as a live camera of this rate is run: the load shedder "
        "(runtime.shed_load) drops the detector's mirrored pass while frames take longer than its interval",
    )
    p.add_argument("--scenarios", help="comma-separated scenario names (accuracy, ablation)")
    p.add_argument("--modalities", help="accuracy: comma-separated, of rgb,thermal,pseudo_ir (default all)")
    p.add_argument(
        "--recordings",
        help="trackers: comma-separated recordings; ablation: a folder of PREFIX_none_sSEED.pkl / "
        "PREFIX_imuflow_sSEED.pkl recordings (bench.tracker_replay record), replayed instead of rendered",
    )
    p.add_argument(
        "--seeds", type=seed_list, help="ablation --recordings: seeds to use, e.g. 1001-1005 or 1001,1003"
    )
    p.add_argument(
        "--noise-px",
        type=number(0.0),
        default=0.0,
        help="ablation --recordings: also count the cells under the floor when only this much random "
        "translation (px per axis, per frame) is added to each homography: the comparison's own noise",
    )
    p.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="ablation --recordings, trackers: a tracker setting over today's defaults, e.g. "
        "reentry.max_s=0 (repeatable)",
    )
    p.add_argument(
        "--peers", default="all", help="trackers: all (installed), none, or names (bench.trackers)"
    )
    p.add_argument(
        "--seed",
        type=number(0, integer=True),
        default=0,
        help="accuracy, ablation: render another instance of every scenario (0: the suite the "
        "README reports; other seeds are held-out checks)",
    )
    p.add_argument(
        "--fps",
        type=number(0, 1000, lo_open=True),
        help="render the scenarios at this frame rate (accuracy, ablation; default 30): a slower "
        "camera, or a pipeline keeping every k-th frame of a live one",
    )
    g = p.add_argument_group("ablation: the attitude as a real autopilot link delivers it (default: exact)")
    g.add_argument(
        "--attitude-latency-ms",
        type=float,
        default=0.0,
        help="unmodelled delay between exposure and the attitude sample",
    )
    g.add_argument(
        "--attitude-rate-hz",
        type=float,
        default=0.0,
        help="hold the latest sample of a stream at this rate (ATTITUDE is 50 Hz; 0: continuous)",
    )
    g.add_argument(
        "--attitude-noise-deg",
        type=float,
        default=0.0,
        help="white noise (1 sigma) on roll, pitch and yaw per sample",
    )
    p.set_defaults(func=_run)
