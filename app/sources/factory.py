"""Pick the source for a ``--source`` spec."""

from __future__ import annotations

from pathlib import Path

from app.config import SourceConfig
from app.errors import InputError
from app.sources.base import FrameSource

LIVE_PREFIXES = ("rtsp://", "rtsps://", "http://", "https://", "udp://", "tcp://", "rtmp://")


def source_kind(spec: str) -> str:
    """``"sim"``, ``"live"`` or ``"file"`` for a spec (camera index, URL and GStreamer pipelines are live)."""
    s = spec.strip()
    if s.startswith("sim:"):
        return "sim"
    if s.isdigit() or s.lower().startswith(LIVE_PREFIXES):
        return "live"
    # A GStreamer pipeline is joined by "!", which a file name may contain too: an existing file wins.
    if "!" in s and not Path(s).expanduser().is_file():
        return "live"
    return "file"


def open_source(cfg: SourceConfig) -> FrameSource:
    """Open the source ``cfg.spec`` describes; :class:`InputError` (one line) when it cannot be opened."""
    spec = cfg.spec.strip()
    kind = source_kind(spec)
    if kind == "sim":
        from app.sources.sim_source import SimSource, attitude_errors_of

        name = spec[4:]
        if not name:
            raise InputError("sim: needs a scenario name, e.g. --source sim:M2")
        sim = SimSource(
            name,
            "rgb" if cfg.modality == "auto" else cfg.modality,
            seed=cfg.sim_seed,
            width=cfg.sim_width,
            height=cfg.sim_height,
            hfov=cfg.hfov_rad,
            duration_s=cfg.sim_duration_s,
            ir_image=cfg.sim_ir_image,
            fps=cfg.fps,
            attitude_errors=attitude_errors_of(cfg),
        )
        if cfg.modality == "auto":
            sim.info.modality_reason = "auto: a sim: source renders its RGB image; --modality ir for thermal"
        return sim
    if kind == "live":
        from app.sources.live_source import LiveSource

        return LiveSource(
            spec,
            cfg.modality,
            hfov_rad=cfg.hfov_rad,
            queue_size=cfg.live_queue_size,
            read_timeout_s=cfg.live_read_timeout_s,
            reconnect_s=cfg.live_reconnect_s,
        )
    from app.sources.video_source import VideoFileSource

    if not Path(spec).exists():
        raise InputError(
            f"{spec}: no such file (sources: video file, camera index, rtsp/http url, "
            "GStreamer pipeline, sim:<scenario>)"
        )
    return VideoFileSource(spec, cfg.modality, hfov_rad=cfg.hfov_rad, fps=cfg.fps)
