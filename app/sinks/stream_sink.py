"""The live annotated video: overlay -> H.264 (PyAV) -> RTP/UDP, what QGC plays in its Fly view.

Runs behind an :class:`AsyncSink` (``build_stream_sink``): live sources get a small drop-oldest
queue, so the pipeline never waits for the encoder; paced sources (video files, the simulator)
block instead, which plays them at their own frame rate. A failure (no such host, an encoder that
will not open) ends the stream, not the run: the first write after it raises once, so the run
summary names it, and every later frame is only counted.
"""

from __future__ import annotations

import contextlib
import logging
import math
import os
import time
from typing import Any

from app.sinks.async_sink import AsyncSink
from app.sinks.base import RunContext
from app.sinks.ground_config import NO_STREAM_ENV, StreamConfig
from app.sinks.h264 import CLOCK_HZ, EncoderSettings, H264Encoder, even_size
from app.sinks.overlay import annotate
from app.sinks.rtp_sender import RtpSender, sdp_text
from mavlink_bridge.camera import VideoStreamAdvert
from mavlink_bridge.mav import mavlink2
from perception.types import FrameResult

log = logging.getLogger(__name__)


class StreamError(RuntimeError):
    """The stream stopped; the run goes on without it."""


def stream_wanted(cfg: StreamConfig, live: bool, simulated: bool) -> bool:
    """Whether this run streams: ``enabled`` true/false as set; auto: live and simulated sources only."""
    if cfg.enabled != "auto":
        return bool(cfg.enabled)
    if os.environ.get(NO_STREAM_ENV, "") not in ("", "0"):
        return False
    return live or simulated


def pace_wanted(cfg: StreamConfig, live: bool) -> bool:
    """Whether frames are sent at the source's rate: auto paces everything but live sources."""
    return (not live) if cfg.pace == "auto" else bool(cfg.pace)


class StreamSink:
    """Annotates, encodes and sends each frame (on the AsyncSink's worker thread)."""

    name = "stream"

    def __init__(self, cfg: StreamConfig, pace: bool = False, draw_tentative: bool = False) -> None:
        self.cfg = cfg
        self.pace = pace
        self.draw_tentative = draw_tentative
        self.encoder: H264Encoder | None = None
        self.sender: RtpSender | None = None
        self.failure: str | None = None
        self._raised = False
        self.frames_sent = 0
        self.frames_skipped = 0
        self.keyframes = 0
        self.encode_ms: list[float] = []
        self.annotate_ms: list[float] = []
        self._fps = 30.0
        self._ts0: float | None = None
        self._wall0 = 0.0
        self._last_pts = -1
        self._size: tuple[int, int] = (0, 0)
        self._t_first: float | None = None
        self._t_last: float | None = None

    # ------------------------------------------------------------------ sink
    def open(self, ctx: RunContext) -> None:
        """Resolve the destination and make the encoder; a failure is kept for the first write."""
        self._fps = ctx.fps if ctx.fps and ctx.fps > 0 else 30.0
        if ctx.intrinsics is not None:
            self._size = even_size(ctx.intrinsics.width, ctx.intrinsics.height)
        self.encoder = H264Encoder(
            EncoderSettings(
                fps=self._fps,
                bitrate_kbps=self.cfg.bitrate_kbps,
                keyframe_interval_s=self.cfg.keyframe_interval_s,
            )
        )
        self.sender = RtpSender(self.cfg.host, self.cfg.port, self._fps, self.cfg.mtu)
        try:
            w, h = self._size if self._size[0] else (640, 480)
            self.sender.open(w, h)
        except (OSError, ValueError) as exc:
            self._fail(f"cannot send to {self.cfg.host}:{self.cfg.port} ({exc})")
            return
        if ctx.out_dir is not None:
            # beside the run's outputs: `ffplay -protocol_whitelist file,udp,rtp stream.sdp`
            with contextlib.suppress(OSError):
                (ctx.out_dir / "stream.sdp").write_text(sdp_text(self.cfg.host, self.cfg.port))
        log.info("stream: RTP/UDP H.264 to %s:%d", self.cfg.host, self.cfg.port)

    def write(self, result: FrameResult) -> None:
        """Send ``result``'s annotated picture.

        Raises:
            StreamError: once, at the first frame after the stream failed.
        """
        if self.failure is not None:
            self.frames_skipped += 1
            if not self._raised:
                self._raised = True
                raise StreamError(self.failure)
            return
        t0 = time.perf_counter()
        img = annotate(result, self.draw_tentative)
        t1 = time.perf_counter()
        pts = self._pts(float(result.frame.timestamp))
        if self.pace:
            self._wait_until(pts)
        try:
            out = self.encoder.encode(img, pts)
            for ef in out:
                self.sender.send(ef)
                self.keyframes += ef.keyframe
        except Exception as exc:  # libx264/FFmpeg errors come in many types; all end the stream
            self._fail(f"encoder failed ({type(exc).__name__}: {exc})")
            self._raised = True
            raise StreamError(self.failure) from exc
        t2 = time.perf_counter()
        self.annotate_ms.append((t1 - t0) * 1000.0)
        self.encode_ms.append(out[0].encode_ms if out else (t2 - t1) * 1000.0)
        self.frames_sent += 1
        self._t_first = t0 if self._t_first is None else self._t_first
        self._t_last = t2

    def close(self) -> None:
        """Stop the muxer and the encoder."""
        if self.sender is not None:
            self.sender.close()
        if self.encoder is not None:
            self.encoder.close()

    # ------------------------------------------------------------ helpers
    def _fail(self, why: str) -> None:
        if self.failure is None:
            self.failure = why
            log.warning("stream: %s; the run goes on without the live video", why)

    def _pts(self, ts: float) -> int:
        """90 kHz ticks since the first frame, strictly increasing (RTP timestamps must not repeat)."""
        if self._ts0 is None:
            self._ts0, self._wall0 = ts, time.perf_counter()
        pts = round((ts - self._ts0) * CLOCK_HZ)
        if not math.isfinite(ts) or pts <= self._last_pts:
            pts = self._last_pts + max(1, round(CLOCK_HZ / self._fps))
        self._last_pts = pts
        return pts

    def _wait_until(self, pts: int) -> None:
        delay = self._wall0 + pts / CLOCK_HZ - time.perf_counter()
        if delay > 0:
            time.sleep(min(delay, 1.0))  # capped: a timestamp jump must not freeze the stream

    # ------------------------------------------------------------ reports
    def advert(self, thermal: bool = False) -> VideoStreamAdvert:
        """What the MAVLink camera advertises for this stream (QGC's RTP/UDP uri is the bare port)."""
        w, h = self.encoder.size if self.encoder and self.encoder.size else self._size
        return VideoStreamAdvert(
            uri=str(self.cfg.port),
            stream_type=mavlink2.VIDEO_STREAM_TYPE_RTPUDP,
            encoding=mavlink2.VIDEO_STREAM_ENCODING_H264,
            bitrate_bps=self.cfg.bitrate_kbps * 1000,
            width=w,
            height=h,
            fps=self._fps,
            thermal=thermal,
            running=self.failure is None,
        )

    def report(self) -> dict[str, Any]:
        """Counts for the run summary."""
        s = self.sender
        span = (self._t_last - self._t_first) if self._t_first is not None and self._t_last else 0.0
        return {
            "destination": f"{self.cfg.host}:{self.cfg.port}",
            "frames_sent": self.frames_sent,
            "frames_skipped": self.frames_skipped,
            "keyframes": self.keyframes,
            "encoder_restarts": self.encoder.restarts if self.encoder else 0,
            "packets": s.packets if s else 0,
            "bytes": s.bytes if s else 0,
            "kbps": round(8 * s.bytes / span / 1000.0, 1) if s and span > 0 else None,
            "send_errors": dict(s.errors) if s else {},
            "failure": self.failure,
        }

    def stage_timings(self) -> dict[str, list[float]]:
        """Per-frame milliseconds of this sink's stages, for the run's per-stage table."""
        return {"stream_annotate": list(self.annotate_ms), "stream_encode": list(self.encode_ms)}


def build_stream_sink(cfg: StreamConfig, live: bool, draw_tentative: bool = False) -> AsyncSink:
    """The stream sink behind its queue: drop-oldest for live sources, blocking (paced) otherwise."""
    pace = pace_wanted(cfg, live)
    inner = StreamSink(cfg, pace=pace, draw_tentative=draw_tentative)
    return AsyncSink(inner, maxsize=cfg.queue_size, policy="block" if pace else "drop_oldest")


def stream_hint(cfg: StreamConfig, source_spec: str, run_dir: str = "<run dir>") -> str | None:
    """What ``eyeinsky run`` prints so a user can watch the stream (None when it will not stream).

    Decided from the source spec before the source opens: ``sim:``, a camera index or a network
    URL streams under ``auto``; a file only with ``--stream``.
    """
    spec = source_spec.strip().lower()
    live_or_sim = spec.startswith(("sim:", "rtsp:", "http:", "https:", "udp:", "rtp:")) or spec.isdigit()
    if not stream_wanted(cfg, live=live_or_sim, simulated=False):
        return None
    return (
        f"live video: RTP/UDP H.264 to {cfg.host}:{cfg.port}. In QGroundControl: Application Settings > "
        f"General > Video, Source 'UDP h.264 Video Stream', port {cfg.port} (with --mavlink the camera "
        "advertises it and QGC opens it by itself); or: ffplay -protocol_whitelist file,udp,rtp "
        f"{run_dir}/stream.sdp"
    )
