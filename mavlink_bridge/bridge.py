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

This module is the thread loop and the composition; each job is its own part, passed only what
it needs (the shared :class:`~mavlink_bridge.link_state.LinkState`, the
:class:`~mavlink_bridge.link_state.Outbox`, the counters, a few callables):

* ``link_life``: open / close, heartbeats in and out, link up and down;
* ``inbound``: routing each received message, the timestamped telemetry into the buffers;
* ``camera_commands``: COMMAND_LONG / COMMAND_INT to our components;
* ``stream_requests``: SET_MESSAGE_INTERVAL, its ACKs, re-requests when a stream's rate falls;
* ``timesync_exchange``: TIMESYNC requests and answers;
* ``frame_queue``: the frames handed over by the pipeline thread;
* ``frame_output``: each frame's messages and the output's own timers.
"""

from __future__ import annotations

import collections
import contextlib
import logging
import select
import socket
import threading
import time
from collections.abc import Callable
from typing import Any

from mavlink_bridge.boot_clock import BootClockWatch
from mavlink_bridge.camera import CameraInfo
from mavlink_bridge.camera_commands import CameraCommands
from mavlink_bridge.command_policy import CommandPolicy
from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.frame_output import FrameOutput
from mavlink_bridge.frame_queue import FrameQueue
from mavlink_bridge.gcs_link import GcsLink
from mavlink_bridge.inbound import InboundRouter, PushTarget, TelemetryIntake
from mavlink_bridge.link_counters import RateMeter, link_counters
from mavlink_bridge.link_life import LinkLife
from mavlink_bridge.link_state import LinkState, Outbox
from mavlink_bridge.obstacles import ObstacleOutput
from mavlink_bridge.rate_watch import RateWatch
from mavlink_bridge.skip_reasons import SkipCounter
from mavlink_bridge.stream_requests import REQUESTED_STREAMS, StreamRequests, interval_sender
from mavlink_bridge.targets import FrameSnapshot, PrimarySelector
from mavlink_bridge.telemetry import TelemetryDecoder
from mavlink_bridge.timesync import ClockMapper
from mavlink_bridge.timesync_exchange import TimesyncExchange
from mavlink_bridge.vehicle_identity import VehicleIdentity

__all__ = ["MavlinkBridge", "PushTarget", "REQUESTED_STREAMS"]

log = logging.getLogger(__name__)
_MAX_RECV_PER_STEP = 500  # messages read per loop turn before the outputs and timers get their turn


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
        self._state = LinkState(cfg.system_id, cfg.autopilot_component_id)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._wake_r, self._wake_w = socket.socketpair()
        self._wake_r.setblocking(False)
        self._wake_w.setblocking(False)
        self.identity = VehicleIdentity(
            cfg.system_id, cfg.vehicle_adopt_heartbeats, cfg.vehicle_adopt_window_s
        )
        allowed = cfg.command_allowed_sysids
        self.policy = CommandPolicy(
            None if allowed is None else tuple(allowed), require_signed=cfg.signing_key is not None
        )
        self.boot_clock = BootClockWatch()
        self.rejections: collections.Counter[str] = collections.Counter()  # impossible values, by reason
        self.acks: collections.Counter[str] = collections.Counter()  # SET_MESSAGE_INTERVAL outcomes
        self.counters: collections.Counter[str] = collections.Counter()
        self._queue = FrameQueue(cfg.output_queue_size, self.counters)
        self._attitude_rate = RateMeter()
        self.rate_watch = RateWatch()
        self.gcs_link = (
            GcsLink(cfg.gcs_url, cfg.gcs_messages, cfg.onboard_component_id) if cfg.gcs_url else None
        )
        self.obstacles = ObstacleOutput(
            cfg.obstacle_min_distance_m, cfg.obstacle_max_distance_m, cfg.obstacle_clear_interval_s
        )
        self.process_ms = self._queue.process_ms  # bridge thread, per frame (ms)
        self.write_to_sent_ms = self._queue.write_to_sent_ms  # submit -> sent (ms)

        # The parts, each given only what it needs (see the module docstring).
        onboard, cam = cfg.onboard_component_id, cfg.camera_component_id
        st, n = self._state, self.counters
        out = self._outbox = Outbox(n, self.gcs_link)
        self._streams = StreamRequests(cfg, self.rate_watch, n, self.acks, interval_sender(out, st, onboard))
        self._timesync = TimesyncExchange(cfg.timesync_interval_s, self.clock, out, onboard, n)
        self._link = LinkLife(
            cfg, st, out, n, self.identity, self.policy, on_up=self._resync, on_down=self._streams.link_lost
        )
        self._frames = FrameOutput(
            cfg, self.selector, self.camera, self.obstacles, self.adsb_skipped, out, n, st.uptime_ms
        )
        commands = CameraCommands(
            cfg, st, self.policy, self.camera, self.selector, out, n,
            trust_sender=self._link.trust_sender, on_track=self._frames.tracking_changed
        )  # fmt: skip
        telemetry = TelemetryIntake(
            self.decoder, self.clock, self.boot_clock, attitude_buffer, position_buffer,
            self._attitude_rate, n, self.rejections, on_reboot=self._restart_requests
        )  # fmt: skip
        self._inbound = InboundRouter(
            (onboard, cam), st, n, self._link, commands, telemetry, self._timesync, self._streams,
            self.rate_watch
        )  # fmt: skip

    # ----------------------------------------------------------------- link state (read-only views)
    @property
    def system_id(self) -> int | None:
        """The vehicle's system id (None until an autopilot heartbeat is adopted)."""
        return self._state.system_id

    @property
    def autopilot_component(self) -> int:
        """The component id of the autopilot whose heartbeats keep the link up."""
        return self._state.autopilot_component

    @property
    def link_up(self) -> bool:
        """True while the autopilot's heartbeats arrive (see ``link_timeout_s``)."""
        return self._state.link_up

    @property
    def simulated(self) -> bool:
        """Flags the targets ADSB_FLAGS_SIMULATED (a simulated run)."""
        return self._frames.simulated

    @simulated.setter
    def simulated(self, value: bool) -> None:
        self._frames.simulated = value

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
        self._link.close()
        if self.gcs_link is not None:
            self.gcs_link.close()

    @property
    def running(self) -> bool:
        return self._thread is not None and self._thread.is_alive()

    def submit(self, snap: FrameSnapshot) -> None:
        """Queue one frame's output for the bridge thread; never blocks (the oldest frame is dropped)."""
        self._queue.put(snap)
        self._wake()

    def pending_frames(self) -> int:
        """Frames queued and not yet sent."""
        return len(self._queue)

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
        self._link.listeners.append(fn)

    def links_up(self) -> dict[str, bool]:
        """Which links are up: ``{"autopilot": bool}``."""
        return {"autopilot": bool(self.link_up)}

    def status(self) -> dict[str, Any]:
        """A JSON-able snapshot of the link state and counters."""
        now = time.monotonic()
        rates = self.rate_watch.status(now)  # received rate of each requested stream
        off = self.clock.offset()
        rtt = self.clock.best_rtt_s()
        last_ap = self._state.last_ap_rx
        return {
            "url": self.cfg.url,
            "running": self.running,
            "connected": self._link.conn is not None,
            "link_up": bool(self.link_up),
            "links": self.links_up(),
            "system_id": self.system_id,
            "autopilot_component": self.autopilot_component,
            "heartbeat_age_s": None if last_ap is None else round(now - last_ap, 3),
            "intervals": self._streams.status(rates),
            "timesync": {
                "source": None if off is None else off[1],
                "offset_s": None if off is None else off[0],
                "rtt_ms": None if rtt is None else round(rtt * 1000.0, 3),
            },
            "gimbal_flags": self.decoder.gimbal_flags,
            "primary_target": self.selector.locked_id
            if self.selector.locked_id is not None
            else self.selector._auto_id,
            "counters": {**_copy(self.counters), **self.obstacles.counters},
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
        t = self._state.last_vehicle_rx
        return t is not None and time.monotonic() - t <= self.cfg.link_timeout_s

    def attitude_rate_hz(self) -> float:
        """ATTITUDE samples per second reaching the buffer over the last 2 s."""
        return self._attitude_rate.rate(time.monotonic())

    def counters_summary(self) -> dict[str, Any]:
        """rx ok/bad/foreign, rejections by reason, reboots, ACK outcomes, commands (see link_counters),
        the requested streams' received rates, and the targets withheld from ADSB / obstacles by reason."""
        now = time.monotonic()
        out = link_counters(_copy(self.counters), _copy(self.rejections), _copy(self.acks))
        out["attitude_rate_hz"] = round(self._attitude_rate.rate(now), 2)
        out["link_up"] = bool(self.link_up)
        out["system_id"] = self.system_id
        out["intervals"] = self._streams.status(self.rate_watch.status(now))
        out["adsb_skipped"] = self.adsb_skipped.as_dict()
        out["obstacles"] = dict(self.obstacles.counters)
        return out

    # ----------------------------------------------------------------- thread
    def _wake(self) -> None:
        with contextlib.suppress(OSError):  # buffer full: the thread is awake anyway
            self._wake_w.send(b"x")

    def _run(self) -> None:
        link = self._link
        while not self._stop.is_set():
            if link.conn is None and not link.open():
                self._stop.wait(self.cfg.reconnect_interval_s)
                continue
            try:
                self._step()
            except Exception as exc:  # a dead socket or a pymavlink surprise: reopen, never die
                log.warning(
                    "MAVLink link %s failed (%s: %s); reconnecting", self.cfg.url, type(exc).__name__, exc
                )
                self.counters["link_errors"] += 1
                link.close()
                link.set_link(False)
                self._stop.wait(self.cfg.reconnect_interval_s)
        link.close()

    def _step(self) -> None:
        conn = self._link.conn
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
            for _ in range(_MAX_RECV_PER_STEP):
                msg = conn.recv_msg()
                if msg is None:
                    break
                self._inbound.handle(msg, time.monotonic())
        self._queue.drain(lambda: self._outbox.ready, self._frames.frame)
        self._timers(time.monotonic())

    def _next_timer(self) -> float:
        """When the next periodic job is due (only jobs that can run now count, or the loop would spin)."""
        now = time.monotonic()
        due = [now + 0.05]
        t = self._link.timeout_due()
        if t is not None:
            due.append(t)
        if self._outbox.ready:
            due.append(self._link.next_heartbeat)
            due += self._frames.due()
            if self._state.link_up:
                due.append(self._timesync.next_due)
                t = self._streams.next_due(now)
                if t is not None:
                    due.append(t)
        return min(due)

    def _timers(self, now: float) -> None:
        self._link.check_timeout(now)
        if self.gcs_link is not None:
            self.gcs_link.tick(now, self._state.system_id)
        if not self._outbox.ready:
            return
        self._link.heartbeats(now)
        link_up = self._state.link_up
        if link_up:
            self._timesync.tick(now)
            self._streams.tick(now)
        self._frames.tick(now, link_up)

    def _resync(self) -> None:
        """The link came up: the autopilot may have rebooted while we could not hear it, so the
        clock mapping starts over and the streams are requested again."""
        self.clock.reset()
        self.boot_clock.reset()
        self.decoder.reset()
        self._restart_requests()

    def _restart_requests(self) -> None:
        # Message rates are per link and lost on reboot: ask again; and sync the clock at once.
        self._streams.restart()
        self._timesync.restart()


def _copy(c: collections.Counter) -> dict:
    # The bridge thread may add a key while another thread copies; retrying is cheaper than
    # locking every count.
    for _ in range(5):
        try:
            return dict(c)
        except RuntimeError:
            continue
    return {}
