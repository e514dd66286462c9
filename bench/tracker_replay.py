"""Record the tracker's inputs on the sim suite once, then replay only the tracker under other settings.

Rendering and detection take ~25 s per 8-s scenario here; the tracker alone takes well under a
second. Recording what the pipeline hands the tracker each frame (detections, frame homography,
timestamp, image size) and replaying that under a changed ``tracker`` section turns a 10-minute
suite run into seconds, which is how tracker rules are compared (size memory and the still
hypothesis were chosen this way, then confirmed by full runs). Replaying the recording's own
tracker settings reproduces the full run's HOTA to the digit. The one approximation: the ego-motion
stage keeps last frame's tracks out of its flow fit, so a changed tracker would have produced
slightly different homographies; confirm a finalist with ``eyeinsky bench accuracy``.

    python -m bench.tracker_replay record --modality rgb --seed 0 --duration 8 --out runs/replay/rgb0.pkl
    python -m bench.tracker_replay replay runs/replay/rgb0.pkl --set size_memory=false --set still_penalty=0.2
    python -m bench.tracker_replay oracle runs/replay/imu_flow.pkl --baseline runs/replay/none.pkl

Recordings are pickles of this project's own dataclasses: load only files you made.
"""

from __future__ import annotations

import argparse
import dataclasses
import pickle
import sys
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import yaml

from app.config import AppConfig, load_app_config
from common.argtypes import number
from common.errors import ConfigError, EyeInSkyError
from perception.tracking import ByteTracker, TrackerConfig
from perception.types import Detection, Homography, Track

FORMAT = 1


@dataclass
class Recording:
    """One scenario's tracker inputs, frame by frame, with its ground truth and raw detections."""

    name: str
    inputs: list[tuple[list[Detection], Homography | None, float, tuple[int, int] | None]]
    gt: Any  # evaluation.Sequence
    detections: Any
    pred: Any  # what the full pipeline reported (replaying its own settings must give the same)
    meta: dict[str, Any] = field(default_factory=dict)


class _RecordingTracker:
    """Wraps the pipeline's tracker and keeps a copy of every call's arguments."""

    def __init__(self, inner: ByteTracker) -> None:
        self.inner = inner
        self.calls: list = []

    def update(self, dets, H, timestamp, image_size=None) -> list[Track]:  # noqa: N803
        kept = [dataclasses.replace(d, box=np.array(d.box, copy=True)) for d in dets]
        self.calls.append((kept, H, timestamp, image_size))
        return self.inner.update(dets, H, timestamp, image_size)


def record(
    cfg: AppConfig, scenarios: list[str], modality: str, duration_s: float | None, seed: int = 0
) -> dict[str, Recording]:
    """Run the full pipeline on each scenario and keep the tracker's inputs."""
    from bench.accuracy import run_suite

    wrapped: dict[str, _RecordingTracker] = {}

    def wrap(name: str, pipeline) -> None:
        wrapped[name] = pipeline.tracker = _RecordingTracker(pipeline.tracker)

    meta = {
        "modality": modality,
        "seed": seed,
        "duration_s": duration_s,
        "fps": cfg.source.fps,
        "tracker": cfg.tracker.model_dump(),
    }
    runs = run_suite(cfg, scenarios, modality, duration_s, seed=seed, on_pipeline=wrap)
    return {
        r.name: Recording(r.name, wrapped[r.name].calls, r.gt, r.detections, r.pred, dict(meta)) for r in runs
    }


def record_real(
    cfg: AppConfig, duration_s: float | None, sensors: tuple[str, ...], limit: int = 0, split: str = "val"
):
    """The real clips of ``split`` (``bench.real_clips``) through the full pipeline, keeping the
    tracker's inputs; recordings are named by clip (``IR_...``, ``RGB_...``).

    ``val``: the validation clips (the tracker's tuning data, ``bench real``). ``train``: the
    detector's training clips, which no tracker rule was chosen on; their detections are better than
    unseen footage gets (the detector learned these clips), so they test the tracker's rules on new
    scenes, not the pipeline's accuracy.
    """
    from bench.real_clips import run_clips
    from evaluation import real_footage as rf

    train, val = rf.split_clips(rf.read_manifest(None))
    chosen = {"val": val, "train": train}[split]
    wrapped: dict[str, _RecordingTracker] = {}

    def wrap(name: str, pipeline) -> None:
        wrapped[name] = pipeline.tracker = _RecordingTracker(pipeline.tracker)

    meta = {"modality": "real", "duration_s": duration_s, "tracker": cfg.tracker.model_dump()}
    out: dict[str, Recording] = {}
    for sensor in sensors:
        clips = sorted((c for c in chosen if c.sensor == sensor), key=lambda c: c.name)[: limit or None]
        for r in run_clips(cfg, clips, duration_s, on_pipeline=wrap):
            rec_meta = {**meta, "sensor": sensor}
            out[r.name] = Recording(r.name, wrapped[r.name].calls, r.gt, r.detections, r.pred, rec_meta)
    return out


def replay(recordings: dict[str, Recording], tracker_cfg: TrackerConfig):
    """The tracker alone over each recording: a list of ``bench.common.SimRun``."""
    from bench.common import SimRun, track_boxes
    from evaluation import Sequence

    runs = []
    for name, r in recordings.items():
        tracker = ByteTracker(tracker_cfg)
        boxes = []
        for f, (dets, H, ts, size) in enumerate(r.inputs):  # noqa: N806
            boxes += track_boxes(f, tracker.update(dets, H, ts, size))
        runs.append(
            SimRun(
                name=name,
                gt=r.gt,
                pred=Sequence(name, boxes, num_frames=r.pred.num_frames),
                detections=r.detections,
            )
        )
    return runs


def without_motion(recs: dict) -> dict:
    """The same recordings with every homography dropped: what the tracker gets with
    ``egomotion.mode: none``. The detections do not depend on the cue set (the ego-motion stage runs
    beside the detector), so this equals a recording made without compensation."""
    return {
        n: dataclasses.replace(r, inputs=[(d, None, t, s) for d, _, t, s in r.inputs])
        for n, r in recs.items()
    }


def jittered(recs: dict, sigma_px: float, seed: int) -> dict:
    """The same recordings with each frame's homography followed by a random translation of
    ``sigma_px`` per axis (one draw per frame); frames without a homography keep none."""
    rng = np.random.default_rng(seed)
    out = {}
    for name, r in recs.items():
        inputs = []
        for dets, H, ts, size in r.inputs:  # noqa: N806
            if H is not None:
                shift = np.eye(3)
                shift[:2, 2] = rng.normal(0.0, sigma_px, 2)
                H = dataclasses.replace(H, matrix=shift @ H.matrix)  # noqa: N806
            inputs.append((dets, H, ts, size))
        out[name] = dataclasses.replace(r, inputs=inputs)
    return out


def save(recordings: dict[str, Recording], path: Path) -> None:
    """Write atomically, so an interrupted recording never leaves a truncated file."""
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_suffix(path.suffix + ".tmp")
    with open(tmp, "wb") as f:
        pickle.dump({"format": FORMAT, "recordings": recordings}, f, protocol=pickle.HIGHEST_PROTOCOL)
    tmp.replace(path)


def load(path: Path) -> dict[str, Recording]:
    """Read a file written by :func:`save`."""
    with open(path, "rb") as f:
        try:
            doc = pickle.load(f)  # noqa: S301 - the project's own recordings only (module docstring)
        except (pickle.UnpicklingError, EOFError, AttributeError, ImportError, IndexError) as exc:
            raise ValueError(f"{path}: not a tracker recording ({type(exc).__name__})") from None
    if not isinstance(doc, dict) or doc.get("format") != FORMAT:
        raise ValueError(f"{path}: not a tracker recording of format {FORMAT}")
    return doc["recordings"]


def tracker_config(base: dict[str, Any], settings: list[str]) -> TrackerConfig:
    """``base`` tracker settings with ``key=value`` overrides (values parsed as YAML), validated."""
    from common.config_loading import validate

    merged = dict(base)
    for kv in settings:
        key, sep, value = kv.partition("=")
        if not sep:
            raise ValueError(f"--set {kv!r}: expected key=value")
        *sections, leaf = key.strip().split(".")  # reentry.max_s=0 sets a key of a section
        node = merged
        for sec in sections:
            node[sec] = dict(node.get(sec) or {})
            node = node[sec]
        node[leaf] = yaml.safe_load(value)
    return validate(merged, TrackerConfig, "tracker")


def table(runs) -> str:
    """Markdown table: HOTA, AssA and IDSW per scenario, then overall."""
    from bench.accuracy import tracking_report

    rep = tracking_report(runs)
    head = "| scenario | HOTA | AssA | IDSW |\n|---|---|---|---|\n"
    rows = [
        f"| {n} | {100 * m.hota:.2f} | {100 * m.assa:.2f} | {m.idsw} |" for n, m in rep.per_sequence.items()
    ]
    m = rep.overall
    rows.append(f"| overall | {100 * m.hota:.2f} | {100 * m.assa:.2f} | {m.idsw} |")
    return head + "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    """``record`` / ``replay`` / ``oracle`` command line (see the module docstring)."""
    p = argparse.ArgumentParser(prog="python -m bench.tracker_replay", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("record", help="run the pipeline on the suite and keep the tracker's inputs")
    r.add_argument("--config", help="app config YAML merged over configs/default.yaml")
    r.add_argument("--modality", choices=("rgb", "thermal", "pseudo_ir"), default="rgb")
    r.add_argument("--seed", type=number(0, integer=True), default=0)
    r.add_argument(
        "--duration", type=number(0, 3600), default=8.0, help="seconds per scenario (0: full length)"
    )
    r.add_argument("--scenarios", help="comma-separated names (default: the 18-scenario suite)")
    r.add_argument("--out", required=True, help="recording file to write")
    rr = sub.add_parser("record-real", help="the same on the real validation clips (bench real)")
    rr.add_argument("--config", default="configs/examples/real_camera.yaml", help="app config YAML")
    rr.add_argument("--duration", type=number(0, 3600), default=3.0, help="seconds per clip (0: whole)")
    rr.add_argument("--sensors", default="IR,RGB", help="comma-separated: IR, RGB")
    rr.add_argument(
        "--limit", type=number(0, 1000, integer=True), default=0, help="clips per sensor (0: all)"
    )
    rr.add_argument(
        "--split",
        choices=("val", "train"),
        default="val",
        help="val: the validation clips (bench real); train: the detector's training clips, on which "
        "no tracker rule was chosen",
    )
    rr.add_argument("--out", required=True, help="recording file to write")
    q = sub.add_parser("replay", help="the tracker alone over a recording, with --set overrides")
    q.add_argument("recording")
    q.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="KEY=VALUE",
        help="tracker setting over the recording's own (repeatable)",
    )
    q.add_argument(
        "--defaults",
        action="store_true",
        help="start from configs/default.yaml's tracker settings instead of the recording's own "
        "(recordings made by older code may name settings that no longer exist)",
    )
    o = sub.add_parser(
        "oracle",
        help="HOTA with perfect IDs on the tracker's boxes and on the detections, and with the ground "
        "truth as detections (bench.association_oracle)",
    )
    o.add_argument("recording")
    o.add_argument("--baseline", help="a recording of the same scenarios to compare with (ego-motion none)")
    o.add_argument(
        "--min-det-iou",
        type=number(0.05, 1.0),
        default=0.5,
        help="IoU a detection needs (perfect detections)",
    )
    o.add_argument("--set", action="append", default=[], metavar="KEY=VALUE", help="as for replay")
    o.add_argument("--defaults", action="store_true", help="as for replay")
    args = p.parse_args(argv)
    try:
        return _command(args)
    except (EyeInSkyError, OSError, ValueError) as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130


def _base_settings(recs: dict[str, Recording], defaults: bool) -> dict[str, Any]:
    """The tracker settings a replay starts from: the recording's own, or the current defaults (for
    real clips the real profile's, as ``bench real`` runs them, not the sim profile of the default
    source)."""
    if defaults:
        if next(iter(recs.values())).meta.get("modality") == "real":
            return real_clip_config(None).tracker.model_dump()
        return load_app_config(None, {}).tracker.model_dump()
    own = next(iter(recs.values())).meta["tracker"]
    try:
        tracker_config(own, [])
    except ConfigError as exc:
        raise ValueError(
            f"{exc} (a recording made by older code: --defaults replays today's settings)"
        ) from None
    return own


def real_clip_config(path: str | None) -> AppConfig:
    """The config ``record-real`` runs the real clips with: the real profile, as ``bench real``
    uses, whatever the default source is (it is a ``sim:`` scenario, which would pick the sim
    profile's detector and box calibration for real footage)."""
    return load_app_config(path, {"runtime": {"progress": False}}, profile="real")


def _command(args: argparse.Namespace) -> int:
    from sim_fixtures.scenario import SUITE_DEFAULT

    if args.cmd == "record":
        cfg = load_app_config(args.config, {"runtime": {"progress": False}})
        names = [s.strip() for s in args.scenarios.split(",")] if args.scenarios else list(SUITE_DEFAULT)
        recs = record(cfg, names, args.modality, args.duration if args.duration > 0 else None, args.seed)
        save(recs, Path(args.out))
        print(f"{len(recs)} scenarios -> {args.out}")
        return 0
    if args.cmd == "record-real":
        cfg = real_clip_config(args.config)
        sensors = tuple(s.strip() for s in args.sensors.split(","))
        recs = record_real(cfg, args.duration if args.duration > 0 else None, sensors, args.limit, args.split)
        save(recs, Path(args.out))
        print(f"{len(recs)} clips -> {args.out}")
        return 0
    recs = load(Path(args.recording))
    cfg = tracker_config(_base_settings(recs, args.defaults), args.set)
    runs = replay(recs, cfg)
    if args.cmd == "replay":
        print(table(runs))
        return 0
    from bench.association_oracle import hota_table, oracle_runs, truth_as_detections

    columns = oracle_runs(recs, runs, args.min_det_iou)
    columns["on truth"] = replay(truth_as_detections(recs), cfg)
    ratios: dict[str, str] = {}
    if args.baseline:
        brecs = load(Path(args.baseline))
        missing = sorted(set(recs) - set(brecs))
        if missing:
            raise ValueError(f"{args.baseline}: no recording of {', '.join(missing)}")
        brecs = {n: brecs[n] for n in recs}
        bcfg = tracker_config(_base_settings(brecs, args.defaults), args.set)
        columns["baseline"] = replay(brecs, bcfg)
        columns["baseline on truth"] = replay(truth_as_detections(brecs), bcfg)
        ratios = {k: "baseline" for k in ("tracker", "perfect IDs", "perfect detections")}
        ratios["on truth"] = "baseline on truth"
    print(hota_table(columns, ratios))
    return 0


if __name__ == "__main__":
    # Run the imported module's main, not this __main__ copy's: a recording pickled here must name
    # bench.tracker_replay.Recording, or only this command line could load it again.
    from bench.tracker_replay import main as _main

    raise SystemExit(_main())
