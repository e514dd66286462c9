"""One ``eyeinsky run``: open the source, build stages and sinks, loop, finalise outputs, summarise."""

from __future__ import annotations

import logging
import math
from collections.abc import Callable
from pathlib import Path
from typing import TYPE_CHECKING, Any

from app.atomic_write import SUMMARY_RESERVE, release_space, reserve_space, write_json_atomic
from app.config import AppConfig
from app.errors import InputError
from app.runtime.attitude_starvation import StarvationMeter
from app.runtime.build import (
    build_pipeline,
    build_sinks,
    detector_input_line,
    sink_drops,
    sink_errors,
    sink_reports,
    sinks_stopped,
    stream_advert,
)
from app.runtime.cpu_steal import STEAL_WARN, cpu_times, steal_share
from app.runtime.load_shedding import LoadShedder
from app.runtime.loop import TelemetryFn, run_loop
from app.runtime.pipeline import Pipeline
from app.runtime.position import PositionBuffer
from app.runtime.signals import StopFlag, stop_on_signals
from app.runtime.stats import latency_stats
from app.sinks.base import RunContext, Sink
from app.sources.base import FrameSource, SourceItem
from app.sources.factory import open_source
from app.sources.prefetch import Prefetch
from common.redaction import redact, redact_text
from perception.types import GTObject

if TYPE_CHECKING:
    from evaluation import Sequence as EvalSequence

log = logging.getLogger(__name__)


def _telemetry_for(cfg: AppConfig, source: FrameSource) -> tuple[TelemetryFn | None, Sink | None]:
    """How attitude reaches frames that do not carry it, and the MAVLink sink when one is configured.

    A telemetry file beside a recorded video is replayed on the video's clock; otherwise the
    MAVLink bridge (if enabled) fills buffers on the host clock, which live frames share.
    """
    from perception.egomotion import AttitudeBuffer

    max_age = cfg.runtime.attitude_max_age_s
    telemetry: TelemetryFn | None = None
    att_buf, pos_buf = AttitudeBuffer(), PositionBuffer()
    if cfg.source.telemetry:
        from app.sources.telemetry import TelemetryReplay, read_telemetry

        atts, poss, warns = read_telemetry(cfg.source.telemetry, cfg.source.telemetry_offset_s)
        source.warnings.extend(warns)
        telemetry = TelemetryReplay(atts, poss, att_buf, pos_buf, max_age_s=max_age).at
    mav_sink = None
    if cfg.mavlink.url is not None:
        from app.sinks.mavlink_sink import build_mavlink_sink

        # Bridge attitude is on the host clock, which only live frames share (and a simulated camera
        # flown by the link, which renders from these buffers).
        fly = (
            getattr(source, "fly_from", None) if cfg.source.sim_fly_from_link and telemetry is None else None
        )
        feeds = telemetry is None and (source.info.live or fly is not None)
        mav_sink = build_mavlink_sink(cfg.mavlink, att_buf if feeds else None, pos_buf if feeds else None)
        mav_sink.bridge.start()  # early, so attitude is flowing before the first frame
        if fly is not None:
            src = cfg.source
            fly(
                att_buf,
                pos_buf,
                src.sim_link_gimbal,
                src.sim_link_wait_s,
                src.sim_link_altitude,
                src.sim_link_loop,
            )
        if feeds:
            bridge = mav_sink.bridge
            meter = StarvationMeter(
                lambda: bridge.link_up or bridge.heard_vehicle(),
                details=lambda: _starve_details(mav_sink),
                rate_hz=bridge.attitude_rate_hz,
                requested_hz=cfg.mavlink.attitude_rate_hz,
            )
            mav_sink.attitude_meter = meter

            def telemetry(t: float):
                att = att_buf.at(t, max_age_s=max_age)
                meter.note(att is not None)
                return att, pos_buf.at(t)

        elif telemetry is None and not source.info.simulated:
            source.warnings.append(
                "MAVLink attitude cannot be aligned with a recorded video's clock; the video runs without "
                "attitude (give its telemetry with --telemetry FILE)"
            )

    return telemetry, mav_sink


def _starve_details(mav_sink) -> str:
    c = mav_sink.bridge.counters_summary()
    return (
        f"rx bad {c['rx']['bad']}, foreign {c['rx']['foreign']}, rejected {sum(c['rejected'].values())}, "
        f"attitude {c['attitude_rate_hz']} Hz at the end"
    )


def evaluate_run(gt: EvalSequence, num_frames: int, mot_path: Path) -> dict[str, Any]:
    """HOTA & co. of a run's ``mot.txt`` against ground truth, over the first ``num_frames`` frames."""
    from evaluation import evaluate_tracking, read_mot_pred

    gt.num_frames = num_frames
    pred = read_mot_pred(mot_path, name=gt.name)
    pred.num_frames = num_frames
    m = evaluate_tracking({gt.name: gt}, {gt.name: pred}).overall
    return {
        "HOTA": 100 * m.hota,
        "DetA": 100 * m.deta,
        "AssA": 100 * m.assa,
        "IDF1": 100 * m.idf1,
        "MOTA": 100 * m.mota,
        "IDSW": m.idsw,
        "Frag": m.frag,
        "IDs": m.ids,
        "GT_IDs": m.gt_ids,
    }


def _ground_truth(info, gt_objects: list[GTObject]) -> EvalSequence | None:
    """The run's GT: the simulator's objects, or ``gt/gt.txt`` beside a recorded video (sim render layout)."""
    from evaluation import read_mot_gt, sequence_from_gt_objects

    if info.simulated:
        return sequence_from_gt_objects(info.name.removeprefix("sim:"), gt_objects)
    gt_path = info.extra.get("gt_path")
    return read_mot_gt(gt_path) if gt_path else None


def _load_shedder(
    cfg: AppConfig, pipeline: Pipeline, info, sinks: list[Sink], announce
) -> LoadShedder | None:
    """A live camera does not wait for a late frame: the shedder that drops optional work instead of
    frames (None when the source is not live, shedding is off or there is nothing to shed); the Zenoh
    status reports it and start-up says so."""
    if not (cfg.runtime.shed_load and info.live):
        return None
    shedder = LoadShedder.for_source(pipeline.detector, info.fps)
    if shedder is None:
        return None
    for s in sinks:
        if hasattr(s, "add_status_source"):  # ground tools see when the pass is shed
            s.add_status_source("load_shedding", shedder.report)
    if announce is not None:
        announce(
            "load shedding: the detector's mirrored pass goes off while frames take longer than the "
            f"camera's frame interval (measured from its frames; it reports {info.fps:g} fps; "
            "runtime.shed_load)"
        )
    return shedder


def run_session(
    cfg: AppConfig,
    out_dir: Path | None,
    *,
    pipeline: Pipeline | None = None,
    source: FrameSource | None = None,
    extra_sinks: list[Sink] | None = None,
    stop: StopFlag | None = None,
    progress: bool | None = None,
    announce: Callable[[str], None] | None = None,
) -> dict[str, Any]:
    """Run the pipeline over the configured source and return the summary (also in ``summary.json``).

    ``pipeline``/``source`` default to the configured ones (tests and benchmarks pass their own).
    ``announce`` gets one line saying the modality the source resolved to and why (``eyeinsky run``
    prints it); ``config.json`` and the summary record the resolved modality, not ``auto``.
    Every sink is closed whatever happens, so outputs are complete after an error or a signal.
    """
    if source is None:
        source = open_source(cfg.source)
        flown = cfg.mavlink.url is not None and cfg.source.sim_fly_from_link and hasattr(source, "fly_from")
        if not source.info.live and not flown:  # a flown sim renders each frame when it is due
            source = Prefetch(source)
    info = source.info
    if cfg.source.modality != info.modality:  # "auto", resolved by the source from its first frame
        cfg = cfg.model_copy(update={"source": cfg.source.model_copy(update={"modality": info.modality})})
    if announce is not None:
        why = f" ({info.modality_reason})" if info.modality_reason else ""
        announce(f"modality: {info.modality}{why}")
        k = info.intrinsics
        fov = math.degrees(k.hfov_rad)
        origin = info.extra.get("intrinsics_from")
        # Ranges scale with the focal length: a user must see which one the run assumed.
        announce(
            f"camera: {k.width}x{k.height}, horizontal FOV {fov:.1f} deg" + (f" ({origin})" if origin else "")
        )
    mav_sink = None
    try:
        pipeline = pipeline or build_pipeline(cfg, info.modality, source.warnings)
        if announce is not None:
            line = detector_input_line(pipeline.detector, info.intrinsics.width, info.intrinsics.height, cfg)
            if line:
                announce(line)
        telemetry, mav_sink = _telemetry_for(cfg, source)
        info = source.info  # a simulated source flown by the link is live from here on
        if out_dir is not None:
            try:
                out_dir.mkdir(parents=True, exist_ok=True)
                write_json_atomic(out_dir / "config.json", redact(cfg.model_dump(mode="json")))
                reserve_space(out_dir / SUMMARY_RESERVE)
            except OSError as exc:
                raise InputError(
                    f"{out_dir}: cannot write the output directory ({exc.strerror or exc})"
                ) from None
        sinks = build_sinks(cfg, out_dir, info.live, info.simulated) + list(extra_sinks or [])
        if mav_sink is not None:
            advert = stream_advert(sinks, thermal=info.modality == "ir")
            if advert is not None:  # QGC then opens the stream from VIDEO_STREAM_INFORMATION by itself
                mav_sink.bridge.camera.set_stream(advert)
            for s in sinks:
                if hasattr(s, "add_link"):  # the Zenoh status message reports the autopilot link
                    s.add_link("mavlink", lambda: "up" if mav_sink.bridge.link_up else "lost")
                if hasattr(s, "add_status_source"):  # and the bridge's counters
                    s.add_status_source("mavlink", mav_sink.bridge.counters_summary)
            sinks.append(mav_sink)
    except BaseException:
        source.close()
        if mav_sink is not None:
            mav_sink.close()
        raise
    ctx = RunContext(
        out_dir=out_dir,
        modality=info.modality,
        intrinsics=info.intrinsics,
        fps=info.fps,
        simulated=info.simulated,
        source=info.name,
        vehicle=cfg.runtime.vehicle,
        config=redact(cfg.model_dump(mode="json")),  # served by the Zenoh config queryable
    )
    gt: list[GTObject] = []
    seen_frames = 0

    def collect(item: SourceItem) -> None:
        nonlocal seen_frames
        if item.gt:
            gt.extend(item.gt)
        seen_frames = item.frame.seq + 1

    stop = stop or StopFlag()
    shedder = _load_shedder(cfg, pipeline, info, sinks, announce)
    opened: list[Sink] = []
    try:
        for s in sinks:
            s.open(ctx)
            opened.append(s)
        host_before = cpu_times()
        with stop_on_signals(stop):
            stats = run_loop(
                source,
                pipeline,
                opened,
                stop=stop,
                telemetry=telemetry,
                max_frames=cfg.runtime.max_frames,
                progress=cfg.runtime.progress if progress is None else progress,
                on_item=collect,
                shedder=shedder,
            )
    finally:
        source.close()
        pipeline.close()
        for s in opened:
            try:
                s.close()
            except Exception as exc:  # one sink failing to close must not lose the others' files
                log.warning("sink %s: close failed (%s: %s)", s.name, type(exc).__name__, exc)
        if mav_sink is not None and mav_sink not in opened:
            mav_sink.close()
    summary = stats.summary(sink_drops(opened))
    if mav_sink is not None:
        summary["mavlink"] = mav_sink.bridge.counters_summary()
        # Targets the MAVLink output left out because their range was too wide to act on.
        summary["mavlink_range_too_uncertain"] = int(
            mav_sink.bridge.counters.get("targets_range_too_uncertain", 0)
        )
        meter = getattr(mav_sink, "attitude_meter", None)
        starved = meter.warning() if meter is not None else None
        if starved:
            log.warning(starved)
            summary["warnings"].append(starved)
    if shedder is not None:
        summary["load_shedding"] = shedder.report()
        if shedder.frames_shed:
            summary["warnings"].append(
                f"the detector's mirrored-frame pass was off for {shedder.frames_shed} of {stats.frames} "
                f"frames: with it the frames took longer than the camera's {shedder.interval_ms:.0f} ms "
                "(runtime.shed_load)"
            )
    summary["warnings"].extend(f"sink {n}: {msg}" for n, msg in sink_errors(opened).items())
    reports, sink_stages = sink_reports(opened)
    if reports:
        summary["sinks"] = reports
    for stage, ms in sink_stages.items():  # on the sinks' threads: beside, not inside, "total"
        if ms:
            summary["latency_ms"][stage] = {k: round(v, 3) for k, v in latency_stats(ms).items()}
    summary["sinks_stopped"] = sinks_stopped(opened)
    for n, why in summary["sinks_stopped"].items():
        summary["warnings"].append(f"sink {n} stopped: {why['error']} writing {why['path']}")
    steal = steal_share(host_before, cpu_times())
    summary["cpu_steal"] = None if steal is None else round(steal, 4)
    if steal is not None and steal > STEAL_WARN:
        summary["warnings"].append(
            f"the hypervisor took {100 * steal:.0f} % of this machine's CPU time during the run (CPU "
            "steal): its latency and dropped frames say as much about the host as about the pipeline"
        )
    summary["source"] = {
        "name": redact_text(info.name),
        "modality": info.modality,
        "modality_reason": info.modality_reason,
        "fps": info.fps,
        "live": info.live,
        "width": info.intrinsics.width,
        "height": info.intrinsics.height,
    }
    if out_dir is not None:
        summary["outputs"] = sorted(p.name for p in out_dir.iterdir() if not p.name.startswith("."))
    mot = out_dir / "mot.txt" if out_dir is not None else None
    if cfg.runtime.evaluate and mot is not None and mot.is_file() and stats.frames:
        try:
            gt_seq = _ground_truth(info, gt)
            if gt_seq is not None:
                summary["evaluation"] = evaluate_run(gt_seq, seen_frames, mot)
        except Exception as exc:  # the run's outputs stand even if scoring fails
            log.warning("evaluation failed: %s: %s", type(exc).__name__, exc)
            summary["evaluation"] = None
    summary["warnings"] = [redact_text(w) for w in summary["warnings"]]  # a camera URL's password
    if out_dir is not None:
        release_space(out_dir / SUMMARY_RESERVE)  # a full disk still has room for the summary
        write_json_atomic(out_dir / "summary.json", summary)
    return summary
