"""The MAVLink link to the autopilot: one background thread owns the connection.

In: ATTITUDE, GIMBAL_DEVICE_ATTITUDE_STATUS and GLOBAL_POSITION_INT (requested with
MAV_CMD_SET_MESSAGE_INTERVAL, ACK checked, retried), mapped onto host monotonic time with
TIMESYNC, pushed into the attitude / position buffers the pipeline interpolates from.

Out: two components on the vehicle's system id, each with a 1 Hz HEARTBEAT: 191 (onboard
computer: ADSB_VEHICLE, OBSTACLE_DISTANCE_3D, STATUSTEXT, NAMED_VALUE_FLOAT, TIMESYNC) and 100
(camera: CAMERA_TRACKING_IMAGE_STATUS, camera protocol v2 answers, TRACK_POINT/RECTANGLE/STOP).

The pipeline thread only calls :meth:`MavlinkBridge.submit` (enqueue, drop-oldest, never blocks);
everything that touches the socket runs on the bridge thread, so pymavlink is never shared
between threads. A lost link or a dead socket is retried forever; a malformed or foreign message
is counted and ignored.

Why this file is long (~950 lines): it is the one place that owns the socket and the bridge
thread's state, and each handler reads and writes that state. The policies it applies live in their
own modules and are tested alone: ``vehicle_identity``, ``command_policy``, ``udp_peers``,
``attitude_guard``, ``boot_clock``, ``rate_watch``, ``obstacles``, ``gcs_link``, ``camera``,
``targets``. Splitting the handlers further would pass that state around instead of holding it.
"""

from __future__ import annotations

import collections
import contextlib
import logging
import math
import select
import socket
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, Protocol

from mavlink_bridge.attitude_guard import attitude_msg_problem, quaternion_problem
from mavlink_bridge.boot_clock import BootClockWatch
from mavlink_bridge.camera import LEGACY_REQUESTS, CameraInfo
from mavlink_bridge.command_policy import CommandPolicy
from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.gcs_link import GcsLink
from mavlink_bridge.link_counters import RateMeter, link_counters
from mavlink_bridge.mav import connect, mavlink2, new_encoder, signing_secret
from mavlink_bridge.obstacles import ObstacleOutput
from mavlink_bridge.rate_watch import RateWatch
from mavlink_bridge.skip_reasons import RANGE_TOO_UNCERTAIN, SkipCounter
from mavlink_bridge.targets import (
    FrameSnapshot,
    PrimarySelector,
    TargetInfo,
    adsb_fields,
    adsb_skip_reason,
    tracking_image_status_fields,
)
from mavlink_bridge.telemetry import TelemetryDecoder
from mavlink_bridge.timesync import ClockMapper
from mavlink_bridge.udp_peers import PeerGate
from mavlink_bridge.vehicle_identity import VehicleIdentity
from perception.geometry.range_mixture import range_too_uncertain

log = logging.getLogger(__name__)
M = mavlink2

REQUESTED_STREAMS = (
    ("ATTITUDE", M.MAVLINK_MSG_ID_ATTITUDE, "attitude_rate_hz"),
    ("GIMBAL_DEVICE_ATTITUDE_STATUS", M.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS, "gimbal_rate_hz"),
    ("GLOBAL_POSITION_INT", M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, "position_rate_hz"),
    ("SYSTEM_TIME", M.MAVLINK_MSG_ID_SYSTEM_TIME, "system_time_rate_hz"),
)
_RESULT_NAMES = {v.name.removeprefix("MAV_RESULT_").lower(): k for k, v in M.enums["MAV_RESULT"].items()}
_RESULT_BY_VALUE = {v: k for k, v in _RESULT_NAMES.items()}


class PushTarget(Protocol):
    """Anything with ``push`` (``perception.egomotion.AttitudeBuffer``, a list-backed test double)."""

    def push(self, item: Any) -> None: ...


@dataclass
class _Stream:
    name: str
    msg_id: int
    rate_hz: float
    state: str = "pending"  # pending | sent | accepted | rejected:<result> | no_ack
    attempts: int = 0
    t_sent: float = 0.0


class MavlinkBridge:
    """Owns one MAVLink connection; start()/stop() run its background thread."""

    def __init__(
        self,
        cfg: MavlinkConfig,
        attitude_buffer: PushTarget | None = None,
        position_buffer: PushTarget | None = None,
    ) -> None:
        if cfg.url is None:
            raise ValueError("MavlinkConfig.url is None: the MAVLink bridge is disabled")
        self.cfg = cfg
        self.attitude_buffer = attitude_buffer
        self.position_buffer = position_buffer
        self.clock = ClockMapper()
        self.decoder = TelemetryDecoder(self.clock.to_host, cfg.gimbal_frame, cfg.gimbal_max_age_s)
        self.selector = PrimarySelector(auto=cfg.auto_primary)
        self.camera = CameraInfo(cfg)
        self.adsb_skipped = SkipCounter()  # confirmed targets withheld from ADSB_VEHICLE, by reason
        self.simulated = False
        self._t0 = time.monotonic()
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._wake_w.setblocking(False)
        self._out_lock = threading.Lock()
        self._out: collections.deque[FrameSnapshot] = collections.deque(maxlen=cfg.output_queue_size)
        self._conn = None
        self._enc: dict[int, Any] = {}
        self.system_id: int | None = cfg.system_id
        self.identity = VehicleIdentity(
            cfg.system_id, cfg.vehicle_adopt_heartbeats, cfg.vehicle_adopt_window_s
        )
        allowed = cfg.command_allowed_sysids
        self.policy = CommandPolicy(
            None if allowed is None else tuple(allowed), require_signed=cfg.signing_key is not None
        )
        self._gate: PeerGate | None = None
        self._last_vehicle_rx: float | None = None  # any message from the vehicle's sysid
        self.boot_clock = BootClockWatch()
        self.rejections: collections.Counter[str] = collections.Counter()  # impossible values, by reason
        self.acks: collections.Counter[str] = collections.Counter()  # SET_MESSAGE_INTERVAL outcomes
        self._attitude_rate = RateMeter()
        self._refusal_log_t = -math.inf
        self.autopilot_component: int = cfg.autopilot_component_id
        self._last_ap_rx: float | None = None
        self.link_up = False
        self._streams = self._new_streams()
        self.rate_watch = RateWatch()
        self.gcs_link = (
            GcsLink(cfg.gcs_url, cfg.gcs_messages, cfg.onboard_component_id) if cfg.gcs_url else None
        )
        self.obstacles = ObstacleOutput(
            cfg.obstacle_min_distance_m, cfg.obstacle_max_distance_m, cfg.obstacle_clear_interval_s
        )
        self._watch_streams()
        self._inflight: _Stream | None = None
        self._ts_pending: dict[int, float] = {}
        self._next: dict[str, float] = collections.defaultdict(float)
        self._tracking_active = False
        self._adsb_last: dict[int, float] = {}
        self._geo_hist: dict[int, tuple[float, float, float, float]] = {}
        self._vel_cache: dict[int, tuple[float, float, float]] = {}
        self._announced: collections.OrderedDict[int, None] = collections.OrderedDict()
        self._statustext_suppressed = 0
        self._last_statustext = -math.inf
        self._fps_ema: float | None = None
        self._last_write_t: float | None = None
        self._last_latency_ms: float | None = None
        self._last_ntracks = 0
        self.counters: collections.Counter[str] = collections.Counter()
        self._listeners: list[Callable[[str, bool], None]] = []
        self._last_pushed: dict[str, float] = {}
        self.process_ms: collections.deque[float] = collections.deque(maxlen=2000)  # bridge thread, per frame
        self.write_to_sent_ms: collections.deque[float] = collections.deque(maxlen=2000)  # submit -> sent

    # ----------------------------------------------------------------- public API
    def start(self) -> MavlinkBridge:
        """Start the background thread (idempotent)."""
        if self._thread is None or not self._thread.is_alive():
            self._stop.clear()
            self._thread = threading.Thread(target=self._run, name="mavlink-bridge", daemon=True)
            self._thread.start()
        return self

    def stop(self, timeout: float = 3.0) -> None:
        """Stop the thread and close the connection."""
        self._stop.set()
        self._wake()
        if self._thread is not None:
            self._thread.join(timeout)
            self._thread = None
        self._close_conn()
        if self.gcs_link is not None:
            self.gcs_link.close()

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def submit(self, snap: FrameSnapshot) -> None:
        """Queue one frame's output for the bridge thread; never blocks (the oldest frame is dropped)."""
        with self._out_lock:
            if len(self._out) == self._out.maxlen:
                self.counters["frames_dropped"] += 1
            self._out.append(snap)
            self.counters["frames_in"] += 1
        self._wake()

    def pending_frames(self) -> int:
        """Frames queued and not yet sent."""
        with self._out_lock:
            return len(self._out)

    def set_video(self, width: int, height: int, fps: float, hfov_rad: float | None, simulated: bool) -> None:
        """Video geometry for CAMERA_INFORMATION / VIDEO_STREAM_INFORMATION, and the SIMULATED flag."""
        self.camera.set_video(width, height, fps, hfov_rad)
        self.simulated = simulated

    def wait_link(self, timeout: float) -> bool:
        """Block (tests, startup) until the autopilot link is up; False on timeout."""
        end = time.monotonic() + timeout
        while time.monotonic() < end:
            if self.link_up:
                return True
            time.sleep(0.01)
        return self.link_up

    def add_link_listener(self, fn: Callable[[str, bool], None]) -> None:
        """Call ``fn(link_name, up)`` on the bridge thread whenever a link goes up or down.

        E.g. ``add_link_listener(lambda n, up: zenoh.set_link_state("mavlink", "up" if up else "lost"))``.
        It must be quick and must not raise into the bridge (exceptions are logged and dropped).
        """
        self._listeners.append(fn)

    def links_up(self) -> dict[str, bool]:
        """Which links are up: ``{"autopilot": bool}``."""
        return {"autopilot": bool(self.link_up)}

    def status(self) -> dict[str, Any]:
        """A JSON-able snapshot of the link state and counters."""
        now = time.monotonic()
        rates = self.rate_watch.status(now)  # received rate of each requested stream
        off = self.clock.offset()
        rtt = self.clock.best_rtt_s()
        return {
            "url": self.cfg.url,
            "running": self.running,
            "connected": self._conn is not None,
            "link_up": bool(self.link_up),
            "links": self.links_up(),
            "system_id": self.system_id,
            "autopilot_component": self.autopilot_component,
            "heartbeat_age_s": None if self._last_ap_rx is None else round(now - self._last_ap_rx, 3),
            "intervals": self._intervals_status(rates),
            "timesync": {
                "source": None if off is None else off[1],
                "offset_s": None if off is None else off[0],
                "rtt_ms": None if rtt is None else round(rtt * 1000.0, 3),
            },
            "gimbal_flags": self.decoder.gimbal_flags,
            "primary_target": self.selector.locked_id
            if self.selector.locked_id is not None
            else self.selector._auto_id,
            "counters": {**self._counters_copy(), **self.obstacles.counters},
            "adsb_skipped": self.adsb_skipped.as_dict(),
            "gcs_link": None if self.gcs_link is None else self.gcs_link.status(),
            "rejections": _copy(self.rejections),
            "attitude_rate_hz": round(self._attitude_rate.rate(now), 2),
            "summary": self.counters_summary(),
        }

    def heard_vehicle(self) -> bool:
        """True when any message from the vehicle arrived within ``link_timeout_s``.

        Wider than ``link_up`` (which needs a heartbeat, 1 Hz): under a flood that loses most
        messages the heartbeats can be lost while attitude still trickles in.
        """
        t = self._last_vehicle_rx
        return t is not None and time.monotonic() - t <= self.cfg.link_timeout_s

    def attitude_rate_hz(self) -> float:
        """ATTITUDE samples per second reaching the buffer over the last 2 s."""
        return self._attitude_rate.rate(time.monotonic())

    def _intervals_status(self, rates: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
        """Each requested stream: its rate, request state, attempts, received rate and re-requests."""
        return {
            s.name: {
                "rate_hz": s.rate_hz,
                "state": s.state,
                "attempts": s.attempts,
                **{k: v for k, v in rates.get(s.name, {}).items() if k != "requested_hz"},
            }
            for s in self._streams.values()
        }

    def counters_summary(self) -> dict[str, Any]:
        """rx ok/bad/foreign, rejections by reason, reboots, ACK outcomes, commands (see link_counters),
        the requested streams' received rates, and the targets withheld from ADSB / obstacles by reason."""
        now = time.monotonic()
        out = link_counters(self._counters_copy(), _copy(self.rejections), _copy(self.acks))
        out["attitude_rate_hz"] = round(self._attitude_rate.rate(now), 2)
        out["link_up"] = bool(self.link_up)
        out["system_id"] = self.system_id
        out["intervals"] = self._intervals_status(self.rate_watch.status(now))
        out["adsb_skipped"] = self.adsb_skipped.as_dict()
        out["obstacles"] = dict(self.obstacles.counters)
        return out

    def _counters_copy(self) -> dict[str, int]:
        # The bridge thread may add a key while we copy; retrying is cheaper than locking every count.
        for _ in range(5):
            try:
                return dict(self.counters)
            except RuntimeError:
                continue
        return {}

    # ----------------------------------------------------------------- thread
    def _wake(self) -> None:
        with contextlib.suppress(OSError):  # buffer full: the thread is awake anyway
            self._wake_w.send(b"x")

    def _new_streams(self) -> dict[int, _Stream]:
        return {
            mid: _Stream(name, mid, float(getattr(self.cfg, key)))
            for name, mid, key in REQUESTED_STREAMS
            if getattr(self.cfg, key) > 0
        }

    def _run(self) -> None:
        while not self._stop.is_set():
            if self._conn is None and not self._open_conn():
                self._stop.wait(self.cfg.reconnect_interval_s)
                continue
            try:
                self._step()
            except Exception as exc:  # a dead socket or a pymavlink surprise: reopen, never die
                log.warning(
                    "MAVLink link %s failed (%s: %s); reconnecting", self.cfg.url, type(exc).__name__, exc
                )
                self.counters["link_errors"] += 1
                self._close_conn()
                self._set_link(False)
                self._stop.wait(self.cfg.reconnect_interval_s)
        self._close_conn()

    def _open_conn(self) -> bool:
        sysid = self.system_id or 1
        try:
            conn = connect(self.cfg.url, sysid, self.cfg.onboard_component_id)
        except Exception as exc:
            self.counters["connect_failures"] += 1
            log.debug("MAVLink connect %s failed: %s", self.cfg.url, exc)
            return False

        def _gone():
            raise ConnectionError("peer closed the connection")

        # pymavlink's TCP link swallows EOF when autoreconnect is off; make it visible.
        conn.handle_eof = _gone
        conn.handle_disconnect = _gone
        if self.cfg.signing_key:
            allow = (lambda mav, msg_id: True) if self.cfg.accept_unsigned else None
            conn.setup_signing(
                signing_secret(self.cfg.signing_key.get_secret_value()),
                sign_outgoing=True,
                allow_unsigned_callback=allow,
                link_id=self.cfg.signing_link_id,
            )
        self._conn = conn
        self._gate = PeerGate(conn)  # udpin: answer only senders that passed the checks below
        self._enc = {}
        if self.system_id is not None:
            self._make_encoders()
        self.counters["connects"] += 1
        log.info("MAVLink connection %s open", self.cfg.url)
        return True

    def _make_encoders(self) -> None:
        assert self._conn is not None and self.system_id is not None
        self._conn.mav.srcSystem = self.system_id
        for comp in (self.cfg.onboard_component_id, self.cfg.camera_component_id):
            self._enc[comp] = new_encoder(self._conn, self.system_id, comp)

    def _close_conn(self) -> None:
        conn, self._conn = self._conn, None
        self._enc = {}
        if conn is not None:
            with contextlib.suppress(Exception):
                conn.close()

    def _step(self) -> None:
        conn = self._conn
        timeout = max(0.0, min(0.05, self._next_timer() - time.monotonic()))
        fds = [self._wake_r]
        if conn.fd is not None:
            fds.append(conn.fd)
        readable, _, _ = select.select(fds, [], [], timeout)
        if self._wake_r in readable:
            try:
                while self._wake_r.recv(4096):
                    pass
            except (BlockingIOError, InterruptedError):
                pass
        if conn.fd is None or conn.fd in readable:
            for _ in range(500):
                msg = conn.recv_msg()
                if msg is None:
                    break
                self._handle(msg, time.monotonic())
        self._drain_outputs()
        self._timers(time.monotonic())

    def _next_timer(self) -> float:
        """When the next periodic job is due (only jobs that can run now count, or the loop would spin)."""
        now = time.monotonic()
        nx, cfg = self._next, self.cfg
        due = [now + 0.05]
        if self.link_up and self._last_ap_rx is not None:
            due.append(self._last_ap_rx + cfg.link_timeout_s)
        if self._enc:
            due += [nx["heartbeat"], nx["tracking_idle"]]
            if self.link_up:
                due.append(nx["timesync"])
                if self._inflight is not None:
                    due.append(self._inflight.t_sent + cfg.command_ack_timeout_s)
                elif any(x.state == "pending" for x in self._streams.values()):
                    due.append(now)
            if cfg.named_value_rate_hz > 0 and self._last_write_t is not None:
                due.append(nx["named_values"])
        return min(due)

    # ----------------------------------------------------------------- link state
    def _set_link(self, up: bool) -> None:
        if up == self.link_up:
            return
        self.link_up = up
        for fn in list(self._listeners):
            try:
                fn("autopilot", up)
            except Exception:
                log.exception("MAVLink link listener failed")
        if up:
            self.counters["link_ups"] += 1
            log.info(
                "MAVLink autopilot link up (system %s component %s)", self.system_id, self.autopilot_component
            )
            # The autopilot may have rebooted while we could not hear it: start the clock mapping over.
            self.clock.reset()
            self.boot_clock.reset()
            self.decoder.reset()
            self._restart_requests()
            self._next["timesync"] = 0.0
        else:
            self.counters["link_losses"] += 1
            log.warning("MAVLink autopilot link down: attitude input stops, pipeline runs on optical flow")
            self._inflight = None

    def _restart_requests(self) -> None:
        # Message rates are per link and lost on reboot: ask again.
        self._streams = self._new_streams()
        self._watch_streams()
        self._inflight = None

    def _watch_streams(self) -> None:
        self.rate_watch.reset({mid: (s.name, s.rate_hz) for mid, s in self._streams.items()})

    def _rerequest_slow_streams(self, now: float) -> None:
        """Ask again for a stream arriving below half its accepted rate (see ``rate_watch``)."""
        for mid, text in self.rate_watch.due(now):
            s = self._streams.get(mid)
            if s is None or s.state == "sent":
                continue
            if text:
                log.warning("MAVLink: %s", text)
                self.counters["rate_warnings"] += 1
            s.state, s.attempts = "pending", 0
            self.counters["rate_rerequests"] += 1

    # ----------------------------------------------------------------- receive
    def _handle(self, msg, now: float) -> None:
        self.counters["rx_messages"] += 1
        try:
            mtype = msg.get_type()
            if mtype == "BAD_DATA" or mtype.startswith("UNKNOWN"):
                self.counters["rx_bad"] += 1
                return
            src, comp = msg.get_srcSystem(), msg.get_srcComponent()
            if src == self.system_id and comp in (
                self.cfg.onboard_component_id,
                self.cfg.camera_component_id,
            ):
                return  # our own messages echoed by a router
            if mtype == "HEARTBEAT":
                self._on_heartbeat(msg, src, comp, now)
                return
            if mtype in ("COMMAND_LONG", "COMMAND_INT"):
                self._on_command(msg, src, comp, now)
                return
            if src != self.system_id:
                self.counters["rx_foreign"] += 1
                return
            self._trust_sender()
            self._last_vehicle_rx = now
            if self.link_up and comp == self.autopilot_component:
                self._last_ap_rx = now  # any autopilot traffic proves the link (heartbeats are only 1 Hz)
            self.rate_watch.on_message(msg.get_msgId(), now)
            if mtype == "ATTITUDE":
                if self._rejected("attitude", attitude_msg_problem(msg)) or not self._on_timestamped(
                    msg, now
                ):
                    return
                att = self.decoder.on_attitude(msg)
                if att is not None and self.attitude_buffer is not None:
                    self._push("attitude", self.attitude_buffer, att)
            elif mtype == "GIMBAL_DEVICE_ATTITUDE_STATUS":
                if self._rejected("gimbal", quaternion_problem(msg.q)) or not self._on_timestamped(msg, now):
                    return
                if self.decoder.on_gimbal(msg):
                    self.counters["gimbal_rx"] += 1
            elif mtype == "GLOBAL_POSITION_INT":
                if not self._on_timestamped(msg, now):
                    return
                pos = self.decoder.on_position(msg)
                if pos is not None and self.position_buffer is not None:
                    self._push("position", self.position_buffer, pos)
            elif mtype == "SYSTEM_TIME":
                self._on_timestamped(msg, now, system_time=True)
            elif mtype == "TIMESYNC":
                self._on_timesync(msg, src, comp, now)
            elif mtype == "COMMAND_ACK":
                self._on_ack(msg)
        except Exception as exc:  # one bad message must never stop the link
            self.counters["rx_errors"] += 1
            log.debug("ignored MAVLink message %r: %s", msg, exc)

    def _push(self, kind: str, buf: PushTarget, item) -> None:
        # Buffers want strictly increasing times: a repeated time_boot_ms (or the mapping moving
        # back by more than a sample period while it converges) would only be rejected there.
        last = self._last_pushed.get(kind)
        if last is not None and item.timestamp <= last:
            self.counters[f"{kind}_not_newer"] += 1
            return
        self._last_pushed[kind] = item.timestamp
        buf.push(item)
        if kind == "attitude":
            self._attitude_rate.tick(time.monotonic())
        self.counters[f"{kind}_pushed"] += 1

    def _trust_sender(self) -> None:
        if self._gate is not None:
            self._gate.trust()

    def _on_heartbeat(self, msg, src: int, comp: int, now: float) -> None:
        verdict = self.identity.on_heartbeat(src, msg.type, msg.autopilot, now)
        if verdict == "adopted":
            self.system_id = src
            self._make_encoders()
        elif verdict != "vehicle":
            self.counters[f"heartbeats_{verdict}"] += 1
            if msg.type == M.MAV_TYPE_GCS and self.policy.refusal(src, self.system_id, msg._signed) is None:
                self._trust_sender()  # a ground station talking to us directly gets our heartbeats
            return
        self._trust_sender()
        self.autopilot_component = comp
        self._last_ap_rx = now
        self._set_link(True)

    def _rejected(self, kind: str, why: str | None) -> bool:
        """Count an impossible value (``why``) of a ``kind`` message; True when it was one."""
        if why is None:
            return False
        self.rejections[f"{kind}_{why}"] += 1
        return True

    def _on_timestamped(self, msg, now: float, system_time: bool = False) -> bool:
        """Check ``time_boot_ms`` against the boot clock; False when the message must be dropped."""
        boot_s = msg.time_boot_ms / 1000.0
        verdict = self.boot_clock.observe(boot_s, now, system_time)
        if verdict == "reboot":
            self.counters["autopilot_reboots"] += 1
            log.warning(
                "MAVLink: autopilot clock went back and SYSTEM_TIME agrees (reboot); "
                "re-syncing and re-requesting streams"
            )
            self.clock.reset()
            self.decoder.reset()
            self._restart_requests()
            self._next["timesync"] = 0.0
        elif verdict != "ok":
            self.rejections[verdict] += 1
            return False
        self.clock.observe_arrival(boot_s, now)
        return True

    def _on_timesync(self, msg, src: int, comp: int, now: float) -> None:
        if msg.tc1 == 0:
            # The autopilot syncs its clock to ours: answer with our time (ns).
            enc = self._enc.get(self.cfg.onboard_component_id)
            if enc is not None:
                enc.timesync_send(time.monotonic_ns(), msg.ts1)
                self.counters["tx_messages"] += 1
            return
        t_send = self._ts_pending.pop(int(msg.ts1), None)
        if t_send is None:
            return  # an answer to somebody else's request
        if self.clock.add_timesync(t_send, now, msg.tc1 * 1e-9):
            self.counters["timesync_samples"] += 1

    def _on_ack(self, msg) -> None:
        tgt = getattr(msg, "target_system", 0)
        if tgt not in (0, self.system_id) or msg.command != M.MAV_CMD_SET_MESSAGE_INTERVAL:
            return
        s = self._inflight
        if s is None:
            return
        self.acks[str(_RESULT_BY_VALUE.get(msg.result, msg.result))] += 1
        if msg.result == M.MAV_RESULT_ACCEPTED:
            s.state = "accepted"
            self._inflight = None
            self.rate_watch.accepted(s.msg_id, time.monotonic())
        elif msg.result == M.MAV_RESULT_IN_PROGRESS:
            s.t_sent = time.monotonic()
        elif msg.result == M.MAV_RESULT_TEMPORARILY_REJECTED:
            pass  # the timeout resends
        else:
            s.state = f"rejected:{_RESULT_BY_VALUE.get(msg.result, msg.result)}"
            self._inflight = None
            log.warning("MAVLink: autopilot refused %s at %.1f Hz (%s)", s.name, s.rate_hz, s.state)

    def _on_command(self, msg, src: int, comp: int, now: float) -> None:
        if msg.target_system not in (0, self.system_id) or self.system_id is None:
            return
        why = self.policy.refusal(src, self.system_id, bool(getattr(msg, "_signed", False)))
        if why is not None:
            # No ACK: a stranger learns nothing and gets nothing sent back (no reflection).
            self.counters[f"commands_refused_{why}"] += 1
            if now - self._refusal_log_t >= 10.0:
                self._refusal_log_t = now
                log.warning("MAVLink: command %d from system %d/%d refused (%s)", msg.command, src, comp, why)
            return
        self._trust_sender()
        cam = self.cfg.camera_component_id
        tc = msg.target_component
        cmd = msg.command
        if tc == cam or (tc == 0 and (cmd in _CAMERA_COMMANDS or self._camera_provides(msg))):
            self._camera_command(msg, src, comp, now)
        elif tc == self.cfg.onboard_component_id:
            self._ack(self.cfg.onboard_component_id, cmd, M.MAV_RESULT_UNSUPPORTED, src, comp)

    def _camera_provides(self, msg) -> bool:
        """A broadcast REQUEST_MESSAGE for a message the camera component sends (others stay silent:
        the autopilot or another component answers those)."""
        if msg.command != M.MAV_CMD_REQUEST_MESSAGE or not (
            math.isfinite(msg.param1) and 0 <= msg.param1 < 2**24
        ):
            return False
        return self.camera.message(int(msg.param1), self._uptime_ms()) is not None

    def _ack(self, from_comp: int, cmd: int, result: int, src: int, comp: int) -> None:
        enc = self._enc.get(from_comp)
        if enc is not None:
            enc.command_ack_send(cmd, result, 0, 0, src, comp)
            self.counters["tx_messages"] += 1

    def _camera_command(self, msg, src: int, comp: int, now: float) -> None:
        cam = self.cfg.camera_component_id
        cmd = msg.command
        p = [float(msg.param1), float(msg.param2), float(msg.param3), float(msg.param4)]
        if cmd == M.MAV_CMD_REQUEST_MESSAGE and not (math.isfinite(p[0]) and 0 <= p[0] < 2**24):
            self._ack(cam, cmd, M.MAV_RESULT_DENIED, src, comp)  # no message id (found by the fuzz test)
            return
        if cmd == M.MAV_CMD_REQUEST_MESSAGE or cmd in LEGACY_REQUESTS:
            msg_id = int(p[0]) if cmd == M.MAV_CMD_REQUEST_MESSAGE else LEGACY_REQUESTS[cmd]
            out = self.camera.message(msg_id, self._uptime_ms())
            self._ack(
                cam, cmd, M.MAV_RESULT_ACCEPTED if out is not None else M.MAV_RESULT_UNSUPPORTED, src, comp
            )
            if out is not None:
                self._send(cam, out)
            return
        if cmd == M.MAV_CMD_CAMERA_TRACK_POINT:
            if not all(0.0 <= v <= 1.0 for v in p[:2]):
                self._ack(cam, cmd, M.MAV_RESULT_DENIED, src, comp)
                return
            tid = self.selector.track_point(p[0], p[1], now)
        elif cmd == M.MAV_CMD_CAMERA_TRACK_RECTANGLE:
            if not all(0.0 <= v <= 1.0 for v in p):
                self._ack(cam, cmd, M.MAV_RESULT_DENIED, src, comp)
                return
            tid = self.selector.track_rectangle(*p, now)
        elif cmd == M.MAV_CMD_CAMERA_STOP_TRACKING:
            self.selector.stop()
            tid = None
        else:
            self._ack(cam, cmd, M.MAV_RESULT_UNSUPPORTED, src, comp)
            return
        self.counters["track_commands"] += 1
        log.info("MAVLink camera command %d from %d/%d: primary target %s", cmd, src, comp, tid)
        self._ack(cam, cmd, M.MAV_RESULT_ACCEPTED, src, comp)
        self._next["tracking_idle"] = 0.0

    # ----------------------------------------------------------------- send
    def _uptime_ms(self) -> int:
        return int((time.monotonic() - self._t0) * 1000) & 0xFFFFFFFF

    def _send(self, comp: int, message) -> bool:
        enc = self._enc.get(comp)
        if enc is None:
            return False
        enc.send(message)
        self.counters["tx_messages"] += 1
        if self.gcs_link is not None:
            self.gcs_link.forward(comp, message)
        return True

    def _timers(self, now: float) -> None:
        nx = self._next
        if self.link_up and self._last_ap_rx is not None and now - self._last_ap_rx > self.cfg.link_timeout_s:
            self._set_link(False)
        if self.gcs_link is not None:
            self.gcs_link.tick(now, self.system_id)
        if not self._enc:
            return
        if now >= nx["heartbeat"]:
            nx["heartbeat"] = now + self.cfg.heartbeat_interval_s
            self._enc[self.cfg.onboard_component_id].heartbeat_send(
                M.MAV_TYPE_ONBOARD_CONTROLLER, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE
            )
            self._enc[self.cfg.camera_component_id].heartbeat_send(
                M.MAV_TYPE_CAMERA, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE
            )
            self.counters["tx_messages"] += 2
        if self.link_up and now >= nx["timesync"]:
            # A quick burst after link-up narrows the offset interval fast, then the configured pace.
            burst = self.counters["timesync_samples"] < 5
            nx["timesync"] = now + (
                min(0.1, self.cfg.timesync_interval_s) if burst else self.cfg.timesync_interval_s
            )
            ts1 = time.monotonic_ns()
            self._ts_pending = {k: v for k, v in self._ts_pending.items() if now - v < 5.0}
            self._ts_pending[ts1] = ts1 * 1e-9
            self._enc[self.cfg.onboard_component_id].timesync_send(0, ts1)
            self.counters["tx_messages"] += 1
        if self.link_up:
            self._rerequest_slow_streams(now)
            self._service_intervals(now)
        if now >= nx["tracking_idle"]:
            nx["tracking_idle"] = now + self.cfg.tracking_status_idle_interval_s
            if not self._tracking_active:
                self._send(
                    self.cfg.camera_component_id,
                    M.MAVLink_camera_tracking_image_status_message(
                        **tracking_image_status_fields(None, 1, 1)
                    ),
                )
        self._named_values(now)
        if self.cfg.send_obstacle_distance_3d and self.link_up:
            clear = self.obstacles.keepalive(self._uptime_ms(), now)
            if clear is not None:
                self._send(self.cfg.onboard_component_id, clear)

    def _service_intervals(self, now: float) -> None:
        s = self._inflight
        if s is not None and now - s.t_sent < self.cfg.command_ack_timeout_s:
            return
        if s is not None and s.attempts > self.cfg.command_retries:
            s.state = "no_ack"
            log.warning(
                "MAVLink: no COMMAND_ACK for SET_MESSAGE_INTERVAL %s after %d tries", s.name, s.attempts
            )
            self._inflight = s = None
        if s is None:
            s = next((x for x in self._streams.values() if x.state == "pending"), None)
            if s is None:
                return
            self._inflight = s
        s.attempts += 1
        s.state = "sent"
        s.t_sent = now
        self._enc[self.cfg.onboard_component_id].command_long_send(
            self.system_id,
            self.autopilot_component,
            M.MAV_CMD_SET_MESSAGE_INTERVAL,
            min(s.attempts - 1, 255),
            float(s.msg_id),
            float(round(1e6 / s.rate_hz)),
            0,
            0,
            0,
            0,
            0,
        )
        self.counters["tx_messages"] += 1

    def _named_values(self, now: float) -> None:
        rate = self.cfg.named_value_rate_hz
        if rate <= 0 or now < self._next["named_values"] or self._last_write_t is None:
            return
        self._next["named_values"] = now + 1.0 / rate
        enc = self._enc[self.cfg.onboard_component_id]
        ms = self._uptime_ms()
        vals = [(b"EIS_FPS", self._fps_ema or 0.0), (b"EIS_NTRK", float(self._last_ntracks))]
        if self._last_latency_ms is not None:
            vals.append((b"EIS_LATMS", self._last_latency_ms))
        for name, v in vals:
            enc.named_value_float_send(ms, name, float(v))
            self.counters["tx_messages"] += 1

    def _drain_outputs(self) -> None:
        while True:
            with self._out_lock:
                if not self._out:
                    return
                snap = self._out.popleft()
            t0 = time.perf_counter()
            if self._enc:
                try:
                    self._emit_frame(snap, time.monotonic())
                    self.counters["frames_sent"] += 1
                except OSError:
                    raise  # the link itself failed: reconnect
                except Exception as exc:  # a value no message can carry: drop this frame, not the link
                    self.counters["frame_errors"] += 1
                    if self.counters["frame_errors"] & (self.counters["frame_errors"] - 1) == 0:
                        log.warning(
                            "MAVLink: could not encode a frame's output (%s: %s)", type(exc).__name__, exc
                        )
            else:
                self.counters["frames_unsent"] += 1  # no system id yet (no autopilot heartbeat)
            self.process_ms.append((time.perf_counter() - t0) * 1000.0)
            self.write_to_sent_ms.append((time.monotonic() - snap.t_write) * 1000.0)

    def _emit_frame(self, snap: FrameSnapshot, now: float) -> None:
        cfg = self.cfg
        if self._last_write_t is not None and snap.t_write > self._last_write_t:
            inst = 1.0 / (snap.t_write - self._last_write_t)
            self._fps_ema = inst if self._fps_ema is None else 0.9 * self._fps_ema + 0.1 * inst
        self._last_write_t = snap.t_write
        self._last_latency_ms = snap.latency_ms
        self._last_ntracks = snap.n_tracks

        primary = self.selector.update(snap, now)
        if primary is not None or self._tracking_active:
            self._send(
                cfg.camera_component_id,
                M.MAVLink_camera_tracking_image_status_message(
                    **tracking_image_status_fields(primary, snap.width, snap.height, self._tracking_mode())
                ),
            )
            self._tracking_active = primary is not None
            self._next["tracking_idle"] = now + cfg.tracking_status_idle_interval_s

        onboard = cfg.onboard_component_id
        confirmed = [t for t in snap.targets if t.confirmed]

        # A range whose sigma is too wide for the autopilot to act on stays off ADSB / obstacles
        # (it still reaches Zenoh and the track files with its sigma).
        # Each use has its gate (mavlink.max_range_sigma_rel, adsb_max_range_sigma_rel).
        def too_uncertain(gate: float) -> set[int]:
            return {
                t.track_id
                for t in confirmed
                if t.range_m is not None and range_too_uncertain(t.range_m, t.range_sigma_m, gate)
            }

        adsb_gate = cfg.adsb_max_range_sigma_rel or cfg.max_range_sigma_rel
        uncertain_obst = too_uncertain(cfg.max_range_sigma_rel) if cfg.send_obstacle_distance_3d else set()
        uncertain = too_uncertain(adsb_gate) if cfg.send_adsb else set()
        if uncertain | uncertain_obst:
            self.counters["targets_range_too_uncertain"] += len(uncertain | uncertain_obst)
        if cfg.send_obstacle_distance_3d:
            ranged = (t for t in confirmed if t.track_id not in uncertain_obst)
            for m in self.obstacles.frame(ranged, self._uptime_ms(), now):
                self._send(onboard, m)
        for t in confirmed:
            skip = adsb_skip_reason(t, cfg.adsb_max_range_m) if cfg.send_adsb else None
            if skip is None and t.track_id in uncertain:
                skip = RANGE_TOO_UNCERTAIN
            if skip is not None:
                self.adsb_skipped.count(skip)
            elif cfg.send_adsb:
                vel = self._geo_velocity(t, snap.frame_timestamp)
                if now - self._adsb_last.get(t.track_id, -math.inf) >= 1.0 / cfg.adsb_rate_hz:
                    self._adsb_last[t.track_id] = now
                    self._send(
                        onboard,
                        M.MAVLink_adsb_vehicle_message(
                            **adsb_fields(t, cfg.adsb_icao_base, self.simulated, vel, self.camera.fps or 30.0)
                        ),
                    )
            if cfg.statustext and t.label == "drone" and t.track_id not in self._announced:
                self._announce(t, now)
        if len(self._adsb_last) > 4096:
            live = {t.track_id for t in snap.targets}
            self._adsb_last = {k: v for k, v in self._adsb_last.items() if k in live}
            self._geo_hist = {k: v for k, v in self._geo_hist.items() if k in live}
            self._vel_cache = {k: v for k, v in self._vel_cache.items() if k in live}

    def _tracking_mode(self) -> int:
        """POINT after the operator's TRACK_POINT, else RECTANGLE (a box is what we track)."""
        if self.selector.mode == M.CAMERA_TRACKING_MODE_POINT:
            return M.CAMERA_TRACKING_MODE_POINT
        return M.CAMERA_TRACKING_MODE_RECTANGLE

    def _geo_velocity(self, t: TargetInfo, ts: float) -> tuple[float, float, float] | None:
        """NED velocity of a geolocated target from its positions >= 0.2 s apart (None until known)."""
        g = t.geo
        prev = self._geo_hist.get(t.track_id)
        if prev is None:
            self._geo_hist[t.track_id] = (ts, g.lat_deg, g.lon_deg, g.alt_m)
            return None
        dt = ts - prev[0]
        if dt < 0.2:
            return self._vel_cache.get(t.track_id)
        dn = math.radians(g.lat_deg - prev[1]) * 6371000.0
        de = math.radians(g.lon_deg - prev[2]) * 6371000.0 * math.cos(math.radians(g.lat_deg))
        vel = (dn / dt, de / dt, -(g.alt_m - prev[3]) / dt)
        self._geo_hist[t.track_id] = (ts, g.lat_deg, g.lon_deg, g.alt_m)
        self._vel_cache[t.track_id] = vel
        return vel

    def _announce(self, t: TargetInfo, now: float) -> None:
        self._announced[t.track_id] = None
        while len(self._announced) > 1000:
            self._announced.popitem(last=False)
        if now - self._last_statustext < self.cfg.statustext_min_interval_s:
            self._statustext_suppressed += 1
            return
        self._last_statustext = now
        text = f"EyeInSky: drone, track {t.track_id}"
        if t.bearing is not None:
            text += f" az {math.degrees(t.bearing.az_body):.0f} el {math.degrees(t.bearing.el_body):.0f}"
        if t.range_m is not None:
            text += f" {t.range_m:.0f}m"
        if self._statustext_suppressed:
            text += f" (+{self._statustext_suppressed} more)"
            self._statustext_suppressed = 0
        self._enc[self.cfg.onboard_component_id].statustext_send(
            M.MAV_SEVERITY_WARNING, text.encode("ascii")[:50]
        )
        self.counters["tx_messages"] += 1
        self.counters["statustext"] += 1


def _copy(c: collections.Counter) -> dict:
    # Another thread may add a key while we copy (see _counters_copy).
    for _ in range(5):
        try:
            return dict(c)
        except RuntimeError:
            continue
    return {}


def _finite(*vals: float) -> bool:
    return all(math.isfinite(v) for v in vals)


_CAMERA_COMMANDS = {
    M.MAV_CMD_CAMERA_TRACK_POINT,
    M.MAV_CMD_CAMERA_TRACK_RECTANGLE,
    M.MAV_CMD_CAMERA_STOP_TRACKING,
}
