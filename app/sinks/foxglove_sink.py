"""Foxglove outputs through ``foxglove-sdk``: the ``run.mcap`` record and the WebSocket live view.

One Foxglove context carries the same channels to both: the camera as H.264 ``CompressedVideo``
(the raw picture; the boxes come as ``ImageAnnotations`` so a panel can toggle them), the
vehicle's and every geolocated target's ``LocationFix``, the track list, telemetry and the
ego-motion cue as JSON. One annotations message per frame, empty when nothing is tracked, so a
scrubbed timeline never shows stale boxes.
"""

from __future__ import annotations

import logging
import math
import time
from pathlib import Path
from typing import Any

import numpy as np

from app.sinks.async_sink import AsyncSink
from app.sinks.base import RunContext
from app.sinks.files_sink import reportable
from app.sinks.ground_config import FoxgloveConfig
from app.sinks.h264 import CLOCK_HZ, EncoderSettings, H264Encoder
from app.sinks.overlay import CLASS_COLOURS, UNKNOWN_COLOUR, track_caption
from perception.types import FrameResult, Track

log = logging.getLogger(__name__)

CAMERA_FRAME = "camera"
TOPICS = {
    "video": "/camera/h264",
    "annotations": "/camera/annotations",
    "vehicle": "/vehicle/location",
    "targets": "/targets/location",
    "tracks": "/tracks",
    "telemetry": "/telemetry",
    "egomotion": "/egomotion",
}


def _colour(label: str, fox_messages) -> Any:
    b, g, r = CLASS_COLOURS.get(label, UNKNOWN_COLOUR)
    return fox_messages.Color(r=r / 255.0, g=g / 255.0, b=b / 255.0, a=1.0)


def _ts(fox_messages, t_ns: int):
    return fox_messages.Timestamp(t_ns // 1_000_000_000, t_ns % 1_000_000_000)


def track_record(t: Track) -> dict[str, Any]:
    """A track as the ``/tracks`` JSON carries it."""
    rec: dict[str, Any] = {
        "id": int(t.track_id),
        "state": str(getattr(t.state, "name", t.state)).lower(),
        "label": t.label,
        "label_confidence": round(float(t.label_confidence), 4),
        "score": round(float(t.score), 4),
        "box": [round(float(v), 2) for v in t.box],
        "frames_since_seen": int(t.time_since_update),
    }
    if t.range is not None and math.isfinite(t.range.range_m):
        rec["range_m"] = round(float(t.range.range_m), 2)
        rec["range_sigma_m"] = round(float(t.range.sigma_m), 2)
    if t.bearing is not None:
        rec["az_body_deg"] = round(math.degrees(t.bearing.az_body), 3)
        rec["el_body_deg"] = round(math.degrees(t.bearing.el_body), 3)
    if t.geo is not None:
        rec["geo"] = {
            "lat": t.geo.lat_deg,
            "lon": t.geo.lon_deg,
            "alt_m": t.geo.alt_m,
            "sigma_m": t.geo.sigma_m,
        }
    return rec


class FoxgloveSink:
    """Logs each frame to an MCAP file and/or a Foxglove WebSocket server.

    A WebSocket port that cannot be bound leaves the record alone: the live view is off and the
    first write says why (once), so the run summary names it.
    """

    name = "foxglove"

    def __init__(self, cfg: FoxgloveConfig, out_dir: Path | None) -> None:
        self.cfg = cfg
        self.out_dir = out_dir
        self.path: Path | None = None
        self.server = None
        self.failure: str | None = None
        self._raised = False
        self.frames = 0
        self.encode_ms: list[float] = []
        self._writer = None
        self._ctx = None
        self._ch: dict[str, Any] = {}
        self._encoder: H264Encoder | None = None
        self._ts0: float | None = None
        self._t0_ns = 0
        self._last_pts = -1
        self._fps = 30.0
        self._bound_port: int | None = None

    @property
    def port(self) -> int | None:
        """The WebSocket server's port (the one bound when the config asked for 0)."""
        return None if self.server is None else int(self.server.port)

    def open(self, ctx: RunContext) -> None:
        """Open the record and the server and create the channels.

        Raises:
            OSError: the record cannot be created (a run that writes files must be able to).
        """
        import foxglove
        from foxglove import channels as ch

        self._fps = ctx.fps if ctx.fps and ctx.fps > 0 else 30.0
        self._ctx = foxglove.Context()
        if self.cfg.mcap and self.out_dir is not None:
            self.path = self.out_dir / self.cfg.mcap_name
            self._writer = foxglove.open_mcap(self.path, allow_overwrite=True, context=self._ctx)
        if self.cfg.websocket:
            try:
                self.server = foxglove.start_server(
                    name="eyeinsky", host=self.cfg.host, port=self.cfg.port, context=self._ctx
                )
                self._bound_port = int(self.server.port)
                log.info("foxglove: live view on ws://%s:%d", self.cfg.host, self._bound_port)
            except Exception as exc:  # the SDK raises its own error types for a port in use
                self.failure = f"WebSocket server on {self.cfg.host}:{self.cfg.port} not started ({exc})"
                log.warning("foxglove: %s; run.mcap is still written", self.failure)
        c = self._ctx
        self._ch = {
            "annotations": ch.ImageAnnotationsChannel(TOPICS["annotations"], context=c),
            "vehicle": ch.LocationFixChannel(TOPICS["vehicle"], context=c),
            "targets": ch.LocationFixChannel(TOPICS["targets"], context=c),
            "tracks": foxglove.Channel(TOPICS["tracks"], message_encoding="json", context=c),
            "telemetry": foxglove.Channel(TOPICS["telemetry"], message_encoding="json", context=c),
            "egomotion": foxglove.Channel(TOPICS["egomotion"], message_encoding="json", context=c),
        }
        if self.cfg.mcap_video or self.cfg.websocket:
            self._ch["video"] = ch.CompressedVideoChannel(TOPICS["video"], context=c)
            self._encoder = H264Encoder(
                EncoderSettings(
                    fps=self._fps,
                    bitrate_kbps=self.cfg.bitrate_kbps,
                    keyframe_interval_s=self.cfg.keyframe_interval_s,
                )
            )

    def _time_ns(self, ts: float) -> int:
        """Wall-clock nanoseconds for a frame timestamp (the record's timeline is the run's own time)."""
        if self._ts0 is None:
            self._ts0, self._t0_ns = ts, time.time_ns()
        dt = ts - self._ts0 if math.isfinite(ts) else 0.0
        return self._t0_ns + int(round(dt * 1e9))

    def write(self, result: FrameResult) -> None:
        """Log one frame on every channel.

        Raises:
            RuntimeError: once, at the first frame after the live view failed to start.
        """
        from foxglove import messages as fm

        if self.failure is not None and not self._raised:
            self._raised = True
            self._log_frame(result, fm)
            raise RuntimeError(self.failure)
        self._log_frame(result, fm)

    def _log_frame(self, result: FrameResult, fm) -> None:
        t_ns = self._time_ns(float(result.frame.timestamp))
        stamp = _ts(fm, t_ns)
        if "video" in self._ch and self._encoder is not None:
            self._log_video(result, fm, stamp, t_ns)
        self._ch["annotations"].log(self._annotations(result, fm, stamp), log_time=t_ns)
        shown = [t for t in result.tracks if reportable(t)]
        self._ch["tracks"].log(
            {"frame": int(result.frame.seq), "tracks": [track_record(t) for t in shown]}, log_time=t_ns
        )
        for t in shown:
            g = t.geo
            if g is not None and all(math.isfinite(v) for v in (g.lat_deg, g.lon_deg, g.alt_m)):
                var = float(g.sigma_m) ** 2
                self._ch["targets"].log(
                    fm.LocationFix(
                        timestamp=stamp,
                        frame_id=f"track_{t.track_id}",
                        latitude=g.lat_deg,
                        longitude=g.lon_deg,
                        altitude=g.alt_m,
                        position_covariance=[var, 0.0, 0.0, 0.0, var, 0.0, 0.0, 0.0, var],
                        position_covariance_type=fm.LocationFixPositionCovarianceType.DiagonalKnown,
                        color=_colour(t.label, fm),
                    ),
                    log_time=t_ns,
                )
        pos = result.position
        if pos is not None:
            self._ch["vehicle"].log(
                fm.LocationFix(
                    timestamp=stamp,
                    frame_id="vehicle",
                    latitude=pos.lat_deg,
                    longitude=pos.lon_deg,
                    altitude=pos.alt_m,
                ),
                log_time=t_ns,
            )
        self._ch["telemetry"].log(self._telemetry(result), log_time=t_ns)
        h = result.homography
        self._ch["egomotion"].log(
            {
                "cue": h.source,
                "inlier_ratio": round(float(h.inlier_ratio), 4),
                "homography": np.asarray(h.matrix, dtype=float).round(6).tolist(),
            },
            log_time=t_ns,
        )
        self.frames += 1

    def _log_video(self, result: FrameResult, fm, stamp, t_ns: int) -> None:
        pts = round((t_ns - self._t0_ns) * CLOCK_HZ / 1e9)
        pts = pts if pts > self._last_pts else self._last_pts + 1
        self._last_pts = pts
        for ef in self._encoder.encode(result.frame.image, pts):
            self.encode_ms.append(ef.encode_ms)
            self._ch["video"].log(
                fm.CompressedVideo(timestamp=stamp, frame_id=CAMERA_FRAME, data=ef.data, format="h264"),
                log_time=t_ns,
            )

    @staticmethod
    def _annotations(result: FrameResult, fm, stamp):
        points, texts = [], []
        for t in result.tracks:
            if not reportable(t) or t.time_since_update > 0:
                continue
            x1, y1, x2, y2 = (float(v) for v in t.box)
            col = _colour(t.label, fm)
            points.append(
                fm.PointsAnnotation(
                    timestamp=stamp,
                    type=fm.PointsAnnotationType.LineLoop,
                    points=[
                        fm.Point2(x=x1, y=y1),
                        fm.Point2(x=x2, y=y1),
                        fm.Point2(x=x2, y=y2),
                        fm.Point2(x=x1, y=y2),
                    ],
                    outline_color=col,
                    thickness=2.0,
                )
            )
            texts.append(
                fm.TextAnnotation(
                    timestamp=stamp,
                    position=fm.Point2(x=x1, y=max(0.0, y1 - 4.0)),
                    text=track_caption(t),
                    font_size=12.0,
                    text_color=col,
                    background_color=fm.Color(r=0.0, g=0.0, b=0.0, a=0.6),
                )
            )
        return fm.ImageAnnotations(points=points, texts=texts)

    @staticmethod
    def _telemetry(result: FrameResult) -> dict[str, Any]:
        out: dict[str, Any] = {"frame": int(result.frame.seq), "timings_ms": dict(result.timings_ms or {})}
        a = result.attitude
        if a is not None:
            out["attitude_deg"] = {
                "roll": math.degrees(a.roll),
                "pitch": math.degrees(a.pitch),
                "yaw": math.degrees(a.yaw),
            }
        p = result.position
        if p is not None:
            out["position"] = {
                "lat": p.lat_deg,
                "lon": p.lon_deg,
                "alt_m": p.alt_m,
                "vn": p.vn,
                "ve": p.ve,
                "vd": p.vd,
            }
        return out

    def close(self) -> None:
        """Finish the record (its index and summary) and stop the server."""
        if self._encoder is not None:
            self._encoder.close()
        if self._writer is not None:
            self._writer.close()
            self._writer = None
        if self.server is not None:
            self.server.stop()
            self.server = None

    def report(self) -> dict[str, Any]:
        """Counts for the run summary."""
        return {
            "mcap": None if self.path is None else self.path.name,
            "websocket_port": self._bound_port,
            "websocket_failure": self.failure,
            "frames": self.frames,
        }

    def stage_timings(self) -> dict[str, list[float]]:
        """Per-frame milliseconds of the Foxglove video encoder."""
        return {"foxglove_encode": list(self.encode_ms)} if self.encode_ms else {}


def build_foxglove_sinks(cfg: FoxgloveConfig, out_dir: Path | None, live: bool) -> list:
    """The Foxglove sink behind its queue (the record of an offline run must be complete: it blocks)."""
    sink = FoxgloveSink(cfg, out_dir if cfg.mcap else None)
    return [AsyncSink(sink, maxsize=cfg.queue_size, policy="drop_oldest" if live else "block")]
