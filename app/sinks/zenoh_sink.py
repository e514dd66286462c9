"""Publish per-frame results on Zenoh (keys and payloads: ``MAVLINK_ZENOH.md``, ``schemas/``).

Keys under ``<prefix>`` (default ``eyeinsky/<vehicle>``):

* ``tracks``: one JSON message per frame, ``frame_result_to_dict`` without detections (tracks.v1).
* ``detections``: the frame's raw detections (detections.v1).
* ``status``: pipeline health at ``status_rate_hz`` (status.v1).
* ``video``: annotated JPEG (``image/jpeg``), optional and rate limited.
* ``alive``: liveliness token, present while the sink is open.
* queryables ``tracks/latest`` (the last tracks message) and ``config`` (the run's resolved config).

``write()`` never touches the network: it snapshots the result into plain dicts and appends them to a
bounded queue (oldest dropped and counted when full); a background thread serialises and publishes
with congestion control DROP, so a slow or absent subscriber cannot stall the pipeline.
"""

from __future__ import annotations

import collections
import json
import logging
import math
import threading
import time
from collections.abc import Callable
from typing import Any

import numpy as np

from app.errors import ConfigError
from app.sinks.base import RunContext
from app.sinks.zenoh_config import ZenohConfig, session_config
from app.sinks.zenoh_security import apply_security
from common.redaction import redact
from perception.serialize import SCHEMA_VERSION, detection_to_dict, frame_result_to_dict
from perception.types import Detection, Frame, FrameResult, Track, TrackState

log = logging.getLogger(__name__)

_STOP = object()
_PIXEL = np.zeros((1, 1, 1), np.uint8)


def one_line_error(exc: BaseException) -> str:
    """A zenoh error as one readable line: drop the Rust source location and anything after a newline."""
    msg = str(exc).strip().splitlines()[0] if str(exc).strip() else type(exc).__name__
    cut = msg.find(" at /")
    return (msg[:cut] if cut > 0 else msg).rstrip(" .")


def detections_payload(result: FrameResult) -> dict[str, Any]:
    """The ``detections`` message of one frame (detections.v1)."""
    f = result.frame
    return {
        "schema_version": SCHEMA_VERSION,
        "frame": int(f.seq),
        "timestamp": None if f.timestamp is None else round(float(f.timestamp), 6),
        "modality": f.modality,
        "width": f.width,
        "height": f.height,
        "detections": [detection_to_dict(d) for d in result.detections],
    }


def annotate_jpeg(image: np.ndarray, tracks: list[dict[str, Any]], max_width: int, quality: int) -> bytes:
    """Draw track boxes and ids on a copy of ``image`` (BGR), downscale to ``max_width``, encode JPEG."""
    import cv2

    img = image
    scale = 1.0
    if img.shape[1] > max_width:
        scale = max_width / img.shape[1]
        img = cv2.resize(img, (max_width, max(1, round(img.shape[0] * scale))), interpolation=cv2.INTER_AREA)
    else:
        img = img.copy()
    for t in tracks:
        x1, y1, x2, y2 = (int(round(v * scale)) for v in t["box"])
        if t["label"] == "drone":
            colour = (0, 0, 255)
        else:
            colour = (0, 255, 0) if t["state"] == "confirmed" else (0, 200, 255)
        cv2.rectangle(img, (x1, y1), (x2, y2), colour, 1)
        cv2.putText(
            img,
            f"{t['id']} {t['label']}",
            (x1, max(10, y1 - 3)),
            cv2.FONT_HERSHEY_SIMPLEX,
            0.4,
            colour,
            1,
            cv2.LINE_AA,
        )
    ok, buf = cv2.imencode(".jpg", img, [int(cv2.IMWRITE_JPEG_QUALITY), int(quality)])
    if not ok:
        raise RuntimeError("JPEG encoding failed")
    return buf.tobytes()


def _finite(v: float | None, nd: int = 3) -> float | None:
    if v is None or not math.isfinite(float(v)):
        return None
    return round(float(v), nd)


def _dumps(payload: dict[str, Any]) -> bytes:
    return json.dumps(payload, separators=(",", ":"), allow_nan=False).encode()


def snapshot_result(r: FrameResult) -> FrameResult:
    """A copy of what serialisation reads, safe to use on another thread while the pipeline goes on.

    Shallow copies plus copied boxes and score dicts; bearing/range/geo are frozen dataclasses and
    shared. The image is replaced by a zero-stride view of its shape: it is not serialised, and queued
    snapshots should not keep frames alive.
    """
    tracks = []
    for t in r.tracks:
        c = object.__new__(Track)
        c.__dict__.update(t.__dict__)
        c.box = np.array(t.box, dtype=float)
        c.class_scores = dict(t.class_scores)
        tracks.append(c)
    dets = [
        Detection(box=np.array(d.box, dtype=float), score=d.score, class_id=d.class_id) for d in r.detections
    ]
    frame = object.__new__(Frame)
    frame.__dict__.update(r.frame.__dict__)
    # keep the shape (width/height are read from it) without holding the pixels while queued
    frame.image = np.broadcast_to(_PIXEL, r.frame.image.shape)
    return FrameResult(
        frame=frame,
        tracks=tracks,
        detections=dets,
        homography=r.homography,
        timings_ms=dict(r.timings_ms),
        dropped_frames=r.dropped_frames,
    )


class ZenohSink:
    """The Zenoh output (implements :class:`app.sinks.base.Sink`).

    If zenoh cannot be imported or the session cannot be opened (bad endpoint, port in use, no router
    in client mode), ``open`` logs one warning and the sink runs degraded (``write`` is a no-op);
    with ``cfg.required`` it raises :class:`ConfigError` with a one-line message instead.
    """

    name = "zenoh"

    def __init__(self, cfg: ZenohConfig | None = None) -> None:
        self.cfg = cfg or ZenohConfig(enabled=True)
        self.prefix = ""
        self.degraded_reason: str | None = None
        self.links: dict[str, str] = {}  # other links' states for the status message (e.g. mavlink)
        self._link_fns: dict[str, Callable[[], str]] = {}
        self._status_sources: dict[str, Callable[[], dict[str, Any]]] = {}
        self._session = None
        self._entities: list[Any] = []
        self._pubs: dict[str, Any] = {}
        self._queue: collections.deque = collections.deque(maxlen=self.cfg.queue_size)
        self._cond = threading.Condition()
        self._thread: threading.Thread | None = None
        self._closing = False
        self._latest_tracks: bytes | None = None
        self._config_bytes = b"{}"
        self._ctx: RunContext | None = None
        # counters (written by one thread each; read for status)
        self.frames = 0
        self.published = 0
        self.queue_dropped = 0
        self.publish_errors = 0
        self.background_cpu_s = 0.0  # CPU time of the publisher thread (serialisation, JPEG, put)
        self._t_open = 0.0
        self._next_status = 0.0
        self._next_video = 0.0
        self._fps_window: collections.deque = collections.deque(maxlen=120)
        self._last_result_info: dict[str, Any] = {}

    # ------------------------------------------------------------------ lifecycle
    @property
    def active(self) -> bool:
        """True while a session is open and results are being published."""
        return self._session is not None and not self._closing

    def open(self, ctx: RunContext) -> None:
        """Open the session, declare publishers, queryables and the liveliness token, start the thread."""
        self._ctx = ctx
        try:
            self.prefix = self.cfg.prefix_for(ctx.vehicle)
        except ValueError as exc:
            raise ConfigError(f"zenoh.key_prefix: {exc}") from None
        # masked again here: a caller building its own RunContext may pass the raw config
        self._config_bytes = json.dumps(redact(ctx.config), default=str, sort_keys=True).encode()
        self._t_open = time.monotonic()
        try:
            import zenoh
        except ImportError as exc:  # a broken install must not stop the pipeline
            self._degrade(f"eclipse-zenoh is not importable ({exc})")
            return
        cfg = self.cfg
        try:
            conf = session_config(cfg.mode, cfg.connect, cfg.listen, cfg.multicast_scouting)
            apply_security(conf, cfg, self.prefix)
            self._session = zenoh.open(conf)
        except Exception as exc:  # zenoh raises ZError; anything else is equally fatal for the session
            where = f"mode={cfg.mode} listen={cfg.listen} connect={cfg.connect}"
            self._degrade(f"cannot open session ({where}): {one_line_error(exc)}")
            return
        try:
            self._declare(zenoh)
        except Exception as exc:
            self._close_session()
            self._degrade(f"cannot declare publishers on {self.prefix}: {one_line_error(exc)}")
            return
        self._thread = threading.Thread(target=self._run, name="zenoh-sink", daemon=True)
        self._thread.start()
        log.info(
            "zenoh: publishing on %s/** (%s, listen=%s, connect=%s)",
            self.prefix,
            cfg.mode,
            cfg.listen,
            cfg.connect,
        )

    def _degrade(self, reason: str) -> None:
        if self.cfg.required:
            raise ConfigError(f"zenoh: {reason}")
        self.degraded_reason = reason
        log.warning("zenoh: %s; continuing without Zenoh output", reason)

    def _declare(self, zenoh) -> None:
        s, cfg, p = self._session, self.cfg, self.prefix
        drop = zenoh.CongestionControl.DROP
        # plain APPLICATION_JSON (no encoding schema suffix): ground tools compare against exactly that;
        # the payload's schema_version and the key name the schema
        json_enc = zenoh.Encoding.APPLICATION_JSON

        def pub(kind: str, enc, priority) -> None:
            self._pubs[kind] = s.declare_publisher(
                f"{p}/{kind}", encoding=enc, congestion_control=drop, priority=priority, express=cfg.express
            )

        if cfg.publish_tracks:
            pub("tracks", json_enc, zenoh.Priority.DATA_HIGH)
        if cfg.publish_detections:
            pub("detections", json_enc, zenoh.Priority.DATA)
        pub("status", json_enc, zenoh.Priority.DATA)
        if cfg.video:
            pub("video", zenoh.Encoding.IMAGE_JPEG, zenoh.Priority.DATA_LOW)
        self._entities.extend(self._pubs.values())
        if cfg.queryables:
            self._entities.append(s.declare_queryable(f"{p}/tracks/latest", self._answer_latest))
            self._entities.append(s.declare_queryable(f"{p}/config", self._answer_config))
        if cfg.liveliness:
            self._entities.append(s.liveliness().declare_token(f"{p}/alive"))
        self._json_enc = json_enc

    def close(self) -> None:
        """Publish what is queued plus a final status, then close the session (the token disappears)."""
        if self._session is None:
            return
        if self._thread is not None:
            with self._cond:
                self._closing = True  # the thread drains the queue, sends a last status, then exits
                self._cond.notify()
            self._thread.join(timeout=3.0)
            if self._thread.is_alive():
                log.warning("zenoh: publisher thread did not finish within 3 s; closing the session anyway")
        self._close_session()
        log.info(
            "zenoh: closed (%d published, %d dropped in queue, %d errors)",
            self.published,
            self.queue_dropped,
            self.publish_errors,
        )

    def _close_session(self) -> None:
        for e in reversed(self._entities):
            try:
                e.undeclare()
            except Exception as exc:  # already gone with a dead session: nothing left to release
                log.debug("zenoh: undeclare failed: %s", exc)
        self._entities.clear()
        self._pubs.clear()
        try:
            self._session.close()
        except Exception as exc:
            log.debug("zenoh: session close failed: %s", exc)
        self._session = None

    # ------------------------------------------------------------------ pipeline side
    def set_link_state(self, name: str, state: str) -> None:
        """Report another link's state (e.g. ``mavlink`` -> ``up``/``lost``) in the status messages."""
        self.links[name] = state

    def add_link(self, name: str, state_fn: Callable[[], str]) -> None:
        """Poll ``state_fn`` for link ``name`` each time a status message is built.

        Example: ``zsink.add_link("mavlink", lambda: "up" if mav_sink.bridge.link_up else "lost")``.
        """
        self._link_fns[name] = state_fn

    def add_status_source(self, name: str, fn: Callable[[], dict[str, Any]]) -> None:
        """Add ``fn()`` (a JSON-able dict) to each status message under ``name`` (the bridge counters)."""
        self._status_sources[name] = fn

    def _extra_status(self) -> dict[str, Any]:
        out = {}
        for name, fn in self._status_sources.items():
            try:
                out[name] = fn()
            except Exception as exc:  # a broken probe must not break status publishing
                log.debug("zenoh: status source %s failed: %s", name, exc)
        return out

    def _link_states(self) -> dict[str, str]:
        out = {"zenoh": "up", **self.links}
        for name, fn in self._link_fns.items():
            try:
                out[name] = str(fn())
            except Exception as exc:  # a broken probe must not break status publishing
                log.debug("zenoh: link state of %s failed: %s", name, exc)
                out[name] = "unknown"
        return out

    def write(self, result: FrameResult) -> None:
        """Snapshot ``result`` and queue it for publication; never blocks on the network.

        Serialisation happens on the publisher thread, so the pipeline only pays for the snapshot
        (tracks and detections copied: the tracker may update its objects in place next frame).
        """
        if not self.active:
            return
        now = time.monotonic()
        self.frames += 1
        self._fps_window.append(now)
        self._last_result_info = {
            "timings_ms": dict(result.timings_ms),
            "dropped": int(result.dropped_frames),
            "total": len(result.tracks),
            "confirmed": sum(1 for t in result.tracks if t.state == TrackState.CONFIRMED),
        }
        image = None
        if self.cfg.video and now >= self._next_video:
            self._next_video = now + 1.0 / self.cfg.video_max_fps
            image = result.frame.image.copy()  # the capture side may reuse its buffer
        self._enqueue(("frame", snapshot_result(result), image))
        if now >= self._next_status:
            self._next_status = now + 1.0 / self.cfg.status_rate_hz
            self._enqueue(("status", self._status("running")))

    def _enqueue(self, item: tuple) -> None:
        with self._cond:
            if len(self._queue) == self._queue.maxlen:
                self.queue_dropped += 1  # deque(maxlen) evicts the oldest on append
            self._queue.append(item)
            self._cond.notify()

    def _status(self, state: str) -> dict[str, Any]:
        now = time.monotonic()
        ctx = self._ctx
        info = self._last_result_info
        timings = info.get("timings_ms", {})
        latency = timings.get("total", sum(timings.values()) if timings else None)
        recent = [t for t in self._fps_window if t >= now - 1.0 / self.cfg.status_rate_hz - 1e-3]
        span = now - recent[0] if len(recent) > 1 else 0.0
        fps = (len(recent) - 1) / span if span > 0 else None
        return {
            "schema_version": SCHEMA_VERSION,
            "vehicle": ctx.vehicle,
            "state": state,
            "time_unix": round(time.time(), 3),
            "uptime_s": round(now - self._t_open, 3),
            "frames": self.frames,
            "fps": None if fps is None else round(fps, 2),
            "latency_ms": _finite(latency),
            "timings_ms": {k: _finite(v) for k, v in timings.items()},
            "pipeline_dropped_frames": info.get("dropped", 0),
            "tracks": {"total": info.get("total", 0), "confirmed": info.get("confirmed", 0)},
            "modality": ctx.modality,
            "source": ctx.source,
            "simulated": bool(ctx.simulated),
            "model_versions": {k: str(v) for k, v in ctx.model_versions.items()},
            "links": self._link_states(),
            "zenoh": {
                "mode": self.cfg.mode,
                "published": self.published,
                "queue_dropped": self.queue_dropped,
                "queue_depth": len(self._queue),
                "publish_errors": self.publish_errors,
            },
            **self._extra_status(),
        }

    # ------------------------------------------------------------------ publisher thread
    def _run(self) -> None:
        while True:
            with self._cond:
                while not self._queue and not self._closing:
                    self._cond.wait()
                item = self._queue.popleft() if self._queue else _STOP
            if item is _STOP:
                item = ("status", self._status("stopping"))
            t0 = time.thread_time()
            try:
                self._publish(item)
            except Exception as exc:  # a failing put must not kill the thread: count, log now and then
                self.publish_errors += 1
                if self.publish_errors == 1 or self.publish_errors % 100 == 0:
                    log.warning(
                        "zenoh: publish failed (%d so far): %s", self.publish_errors, one_line_error(exc)
                    )
            finally:
                self.background_cpu_s += time.thread_time() - t0
            if item[0] == "status" and item[1]["state"] == "stopping":
                return

    def _put(self, kind: str, data: bytes) -> None:
        pub = self._pubs.get(kind)
        if pub is not None:
            pub.put(data)
            self.published += 1

    def _publish(self, item: tuple) -> None:
        if item[0] == "status":
            self._put("status", _dumps(item[1]))
            return
        _, result, image = item
        payload = frame_result_to_dict(result, include_detections=self.cfg.tracks_include_detections)
        data = _dumps(payload)
        self._latest_tracks = data
        self._put("tracks", data)
        if self.cfg.publish_detections:
            self._put("detections", _dumps(detections_payload(result)))
        if image is not None:
            cfg = self.cfg
            self._put(
                "video", annotate_jpeg(image, payload["tracks"], cfg.video_max_width, cfg.video_jpeg_quality)
            )

    # ------------------------------------------------------------------ queryables (zenoh threads)
    def _answer_latest(self, query) -> None:
        data = self._latest_tracks
        if data is None:
            query.reply_err(json.dumps({"error": "no frame published yet"}).encode(), encoding=self._json_enc)
        else:
            enc = self._json_enc
            query.reply(f"{self.prefix}/tracks/latest", data, encoding=enc)

    def _answer_config(self, query) -> None:
        query.reply(f"{self.prefix}/config", self._config_bytes, encoding=self._json_enc)
