"""``FakeAutopilot``: a pymavlink stand-in for ArduPilot Copter with one or more links.

System 1 component 1, ``MAV_TYPE_QUADROTOR`` / ``MAV_AUTOPILOT_ARDUPILOTMEGA`` heartbeat at 1 Hz on
every link; ATTITUDE, GIMBAL_DEVICE_ATTITUDE_STATUS (flags 44, quaternion relative to the body like
ArduPilot's servo mount), GLOBAL_POSITION_INT, SYSTEM_TIME and DISTANCE_SENSOR streamed per link at
rates that MAV_CMD_SET_MESSAGE_INTERVAL and REQUEST_DATA_STREAM change (``streams``); TIMESYNC
answered and requested every 10 s; MAV_CMD_REQUEST_MESSAGE answered. Between links it routes like
ArduPilot (``routing``); parameters, ADS-B, proximity and the arming check follow ``vehicle``.

Link 0 is ``url`` (SITL's SERIAL0, TCP 5760: the GCS or MAVProxy); ``serial_urls`` are SERIAL1...
(TCP 5762, 5763: a companion computer).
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
from collections.abc import Sequence
from dataclasses import dataclass, field

from mavlink_bridge.mav import connect, mavlink2, mavutil
from mavlink_bridge.tlog import Sample
from sim_fixtures.autopilot import streams
from sim_fixtures.autopilot.flight import FlightState
from sim_fixtures.autopilot.providers import synthetic_telemetry
from sim_fixtures.autopilot.routing import Router
from sim_fixtures.autopilot.vehicle import DEFAULT_PARAMS, VehicleState

log = logging.getLogger(__name__)
M = mavlink2
ARDUPILOT_GIMBAL_FLAGS = (
    M.GIMBAL_DEVICE_FLAGS_ROLL_LOCK
    | M.GIMBAL_DEVICE_FLAGS_PITCH_LOCK
    | M.GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME
)  # 44, what SITL sends


@dataclass(frozen=True)
class SentAttitude:
    """What the fake sent in one ATTITUDE (for tests comparing with what the bridge decoded)."""

    time_boot_ms: int
    t_host: float  # host monotonic at send
    t_true: float  # host monotonic the time_boot_ms stands for (start + boot time / clock rate)
    roll: float
    pitch: float
    yaw: float
    gimbal_q: tuple[float, float, float, float] | None


@dataclass
class _Link:
    url: str
    conn: object
    rates_hz: dict[int, float]
    next_t: collections.defaultdict = field(default_factory=lambda: collections.defaultdict(float))
    last_ms: dict[int, int] = field(default_factory=dict)
    sent: collections.Counter = field(default_factory=collections.Counter)  # message type -> count


class FakeAutopilot:
    """Replays telemetry as an ArduPilot-like autopilot on ``url`` (+ ``serial_urls``), in a thread."""

    DEFAULT_RATES_HZ = {
        M.MAVLINK_MSG_ID_ATTITUDE: 50.0,
        M.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS: 20.0,
        M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 10.0,
        M.MAVLINK_MSG_ID_SYSTEM_TIME: 1.0,
        M.MAVLINK_MSG_ID_DISTANCE_SENSOR: 4.0,
        M.MAVLINK_MSG_ID_ADSB_VEHICLE: 0.0,  # Copter's SRn_ADSB default
    }

    def __init__(
        self,
        url: str = "udpout:127.0.0.1:14551",
        samples: Sequence[Sample] | None = None,
        *,
        serial_urls: Sequence[str] = (),
        system_id: int = 1,
        component_id: int = 1,
        rates_hz: dict[int, float] | None = None,
        gimbal_flags: int = ARDUPILOT_GIMBAL_FLAGS,
        loop: bool = True,
        ignore_interval_commands: int = 0,
        timesync_request_interval_s: float = 10.0,
        clock_drift_ppm: float = 0.0,
        record_limit: int = 20000,
        params: dict[str, float] | None = None,
    ) -> None:
        self.url = url
        self.urls = [url, *serial_urls]
        self.samples = list(samples) if samples is not None else synthetic_telemetry()
        if not self.samples:
            raise ValueError("no telemetry samples")
        self.system_id, self.component_id = system_id, component_id
        self._initial_rates = dict(self.DEFAULT_RATES_HZ)
        self._initial_rates.update(rates_hz or {})
        self.gimbal_flags = gimbal_flags
        self.loop = loop
        self.ignore_interval_commands = ignore_interval_commands
        self.timesync_request_interval_s = timesync_request_interval_s
        self.clock_rate = 1.0 + clock_drift_ppm * 1e-6
        unknown = set(params or {}) - set(DEFAULT_PARAMS)
        if unknown:
            raise ValueError(f"unknown parameter(s) {', '.join(sorted(unknown))}")
        self.vehicle = VehicleState(params={**DEFAULT_PARAMS, **(params or {})})
        self.router = Router(system_id, component_id)
        self.flight = FlightState()
        self.links: list[_Link] = []
        self.interval_requests: list[tuple[int, float, int]] = []  # (msg id, interval us, confirmation)
        self.stream_requests: list[tuple[int, int, int, int]] = []  # (link, stream id, rate, start_stop)
        self.sent_attitudes: collections.deque[SentAttitude] = collections.deque(maxlen=record_limit)
        self.received: collections.Counter[tuple[str, int, int]] = collections.Counter()
        self.received_by_link: collections.Counter[tuple[int, str]] = collections.Counter()
        self.last_received: dict[str, object] = {}
        self.received_log: collections.deque = collections.deque(maxlen=record_limit)
        self.forwarded: collections.Counter[tuple[str, int]] = collections.Counter()  # (type, to link)
        self.sent: collections.Counter[tuple[str, str]] = collections.Counter()  # (link url, type)
        self.statustexts: list[str] = []
        self.timesync_rtts_ms: list[float] = []
        self.commands: list[tuple[int, int, int, tuple[float, ...]]] = []  # (cmd, src, comp, params)
        self.reboots = 0
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self.error: BaseException | None = None
        self.t_start = 0.0
        self._dur = max(self.samples[-1][0].timestamp - self.samples[0][0].timestamp, 1e-3)

    # --- compatibility with the one-link fake: link 0's connection and rates
    @property
    def _conn(self):
        return self.links[0].conn if self.links else None

    @property
    def rates_hz(self) -> dict[int, float]:
        return self.links[0].rates_hz if self.links else self._initial_rates

    # --- lifecycle
    def start(self, timeout: float = 5.0) -> FakeAutopilot:
        """Open the links and start streaming; returns once the sockets are open."""
        self._stop.clear()
        self._ready.clear()
        self._thread = threading.Thread(target=self._run, name="fake-autopilot", daemon=True)
        self._thread.start()
        if not self._ready.wait(timeout):
            raise RuntimeError(f"fake autopilot on {self.url} did not start")
        if self.error is not None:
            raise RuntimeError(f"fake autopilot on {self.url} failed: {self.error}")
        return self

    def stop(self) -> None:
        """Stop streaming and close the sockets (the links go silent, like a killed autopilot)."""
        self._stop.set()
        if self._thread is not None:
            self._thread.join(3.0)
            self._thread = None

    def __enter__(self) -> FakeAutopilot:
        return self.start()

    def __exit__(self, *exc) -> None:
        self.stop()

    # --- clock and telemetry
    def boot_s(self, t_host: float | None = None) -> float:
        """Autopilot boot time (s) at host monotonic time ``t_host`` (default now)."""
        t = time.monotonic() if t_host is None else t_host
        return (t - self.t_start) * self.clock_rate

    def host_time_of_boot_ms(self, boot_ms: int) -> float:
        """Host monotonic time that an autopilot ``time_boot_ms`` stands for."""
        return self.t_start + (boot_ms / 1000.0) / self.clock_rate

    def sample_at(self, boot_s: float) -> Sample:
        """Telemetry sample at boot time ``boot_s`` (latest at or before it; loops when ``loop``)."""
        t0 = self.samples[0][0].timestamp
        rel = boot_s % self._dur if self.loop else min(boot_s, self._dur)
        lo, hi = 0, len(self.samples) - 1
        while lo < hi:  # last sample with timestamp - t0 <= rel
            mid = (lo + hi + 1) // 2
            if self.samples[mid][0].timestamp - t0 <= rel:
                lo = mid
            else:
                hi = mid - 1
        return self.samples[lo]

    def link_rate_hz(self, link: int, msg_id: int) -> float:
        """The rate ``msg_id`` is streamed at on ``link`` now."""
        return self.links[link].rates_hz.get(msg_id, 0.0)

    # --- thread
    def _run(self) -> None:
        try:
            for u in self.urls:
                conn = connect(u, self.system_id, self.component_id)
                self.links.append(_Link(u, conn, dict(self._initial_rates)))
        except Exception as exc:
            self.error = exc
            self._close_all()
            self._ready.set()
            return
        self.t_start = time.monotonic()
        for ln in self.links:
            ln.next_t["timesync"] = self.t_start + 0.5
        self._ready.set()
        try:
            while not self._stop.is_set():
                fds = {ln.conn.fd: i for i, ln in enumerate(self.links) if ln.conn.fd is not None}
                r, _, _ = select.select(list(fds), [], [], 0.005)
                for fd in r:
                    i = fds[fd]
                    conn = self.links[i].conn
                    if self._peer_closed(conn):
                        continue
                    for _ in range(200):
                        try:
                            msg = conn.recv_msg()
                        except Exception:  # garbage on the wire
                            continue
                        if msg is None:
                            break
                        self._handle(msg, i)
                now = time.monotonic()
                for i in range(len(self.links)):
                    self._emit(i, now)
        except Exception as exc:
            # Recorded, not raised: an exception escaping a thread only prints a traceback while the
            # caller carries on; run_from_args polls ``error`` and reports it as a one-line failure.
            log.debug("fake autopilot on %s stopped", self.url, exc_info=True)
            self.error = exc
        finally:
            self._close_all()

    def _close_all(self) -> None:
        for ln in self.links:
            with contextlib.suppress(Exception):
                ln.conn.close()
        self.links = []

    @staticmethod
    def _peer_closed(conn) -> bool:
        """tcpin: the client hung up (pymavlink would keep returning empty reads); wait for the next one."""
        port = getattr(conn, "port", None)
        if not isinstance(conn, mavutil.mavtcpin) or port is None or conn.fd != port.fileno():
            return False
        try:
            if port.recv(1, socket.MSG_PEEK) != b"":
                return False
        except (BlockingIOError, InterruptedError):
            return False
        except OSError:
            pass
        port.close()
        conn.port = None
        conn.fd = conn.listen.fileno()
        return True

    @staticmethod
    def _can_send(conn) -> bool:
        # A tcpin link with no client yet (or udpin before any peer) has nowhere to write.
        if isinstance(conn, mavutil.mavtcpin):
            return getattr(conn, "port", None) is not None
        if isinstance(conn, mavutil.mavudp) and conn.udp_server:
            return bool(getattr(conn, "clients", None))
        return True

    def _emit(self, i: int, now: float) -> None:
        ln = self.links[i]
        if not self._can_send(ln.conn):
            return
        mav = ln.conn.mav
        nx = ln.next_t
        if now >= nx["hb"]:
            nx["hb"] = now + 1.0
            base = M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_STABILIZE_ENABLED
            if self.vehicle.armed:
                base |= M.MAV_MODE_FLAG_SAFETY_ARMED
            mav.heartbeat_send(
                M.MAV_TYPE_QUADROTOR,
                M.MAV_AUTOPILOT_ARDUPILOTMEGA,
                base,
                self.flight.mode,
                M.MAV_STATE_ACTIVE,
            )
        if self.timesync_request_interval_s > 0 and now >= nx["timesync"]:
            nx["timesync"] = now + self.timesync_request_interval_s
            mav.timesync_send(0, int(self.boot_s(now) * 1e9))
        boot_ms = int(self.boot_s(now) * 1000.0)
        for mid, rate in ln.rates_hz.items():
            key = f"m{mid}"
            if rate <= 0 or now < nx[key]:
                continue
            # Keep the schedule (not now + period) so the mean rate is exact; resync after a stall.
            nt = nx[key] + 1.0 / rate
            nx[key] = nt if nt > now else now + 1.0 / rate
            if ln.last_ms.get(mid) == boot_ms:
                continue  # catching up after a stall: an autopilot never stamps two samples alike
            ln.last_ms[mid] = boot_ms
            self._send_stream(ln, mid, boot_ms, now)

    def _send_stream(self, ln: _Link, mid: int, boot_ms: int, now: float) -> bool:
        mav = ln.conn.mav
        att, pos = self.flight.apply(*self.sample_at(boot_ms / 1000.0), now)
        if mid == M.MAVLINK_MSG_ID_ATTITUDE:
            if ln is self.links[0]:
                # Recorded before it goes out: a peer on loopback can receive it (and a test compare it
                # with this record) before this thread gets the GIL back.
                self.sent_attitudes.append(
                    SentAttitude(
                        boot_ms,
                        now,
                        self.host_time_of_boot_ms(boot_ms),
                        att.roll,
                        att.pitch,
                        att.yaw,
                        att.gimbal_q,
                    )
                )
            mav.attitude_send(
                boot_ms, att.roll, att.pitch, att.yaw, att.rollspeed, att.pitchspeed, att.yawspeed
            )
        elif mid == M.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS:
            if att.gimbal_q is None:
                return False
            nan = float("nan")
            mav.gimbal_device_attitude_status_send(
                0, 0, boot_ms, self.gimbal_flags, list(att.gimbal_q), nan, nan, nan, 0, nan, nan, 1
            )
        elif mid == M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT:
            if pos is None:
                return False
            hdg = int(round(math.degrees(att.yaw) % 360.0 * 100)) % 36000
            mav.global_position_int_send(
                boot_ms,
                int(round(pos.lat_deg * 1e7)),
                int(round(pos.lon_deg * 1e7)),
                int(round(pos.alt_m * 1000)),
                int(round(pos.relative_alt_m * 1000)),
                int(round(pos.vn * 100)),
                int(round(pos.ve * 100)),
                int(round(pos.vd * 100)),
                hdg,
            )
        elif mid == M.MAVLINK_MSG_ID_SYSTEM_TIME:
            mav.system_time_send(0, boot_ms)  # Unix time 0: no GPS time (SITL before lock)
        elif mid == M.MAVLINK_MSG_ID_DISTANCE_SENSOR:
            fields = self.vehicle.distance_sensor_fields(now, boot_ms)
            for f in fields:
                mav.send(M.MAVLink_distance_sensor_message(**f))
            if not fields:
                return False
        elif mid == M.MAVLINK_MSG_ID_ADSB_VEHICLE:
            # AP_ADSB::send_adsb_vehicle: one list entry per call, round robin.
            lst = self.vehicle.adsb_list(now)
            if not lst:
                return False
            k = ln.sent["ADSB_VEHICLE"] % len(lst)
            mav.send(lst[k])
        elif mid == M.MAVLINK_MSG_ID_HEARTBEAT:
            mav.heartbeat_send(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 4, M.MAV_STATE_ACTIVE)
        else:
            return False
        name = M.mavlink_map[mid].msgname if mid in M.mavlink_map else str(mid)
        ln.sent[name] += 1
        self.sent[(ln.url, name)] += 1
        return True

    def _vehicle_latlon(self) -> tuple[float, float] | None:
        _, pos = self.sample_at(self.boot_s())
        return None if pos is None else (pos.lat_deg, pos.lon_deg)

    def _statustext(self, severity: int, text: str) -> None:
        self.statustexts.append(text)
        for ln in self.links:
            if self._can_send(ln.conn):
                ln.conn.mav.statustext_send(severity, text.encode("ascii")[:50])

    def _handle(self, msg, link: int) -> None:
        mt = msg.get_type()
        if mt == "BAD_DATA":
            return
        src, comp = msg.get_srcSystem(), msg.get_srcComponent()
        now = time.monotonic()
        self.received[(mt, src, comp)] += 1
        self.received_by_link[(link, mt)] += 1
        self.last_received[mt] = msg
        self.received_log.append((now, msg))
        out, local = self.router.route(link, msg, len(self.links))
        buf = msg.get_msgbuf()
        for ch in out:
            if self._can_send(self.links[ch].conn):
                self.links[ch].conn.write(buf)
                self.forwarded[(mt, ch)] += 1
        if not local:
            return
        mav = self.links[link].conn.mav
        if mt == "TIMESYNC":
            if msg.tc1 == 0:
                mav.timesync_send(int(self.boot_s() * 1e9), msg.ts1)
            else:
                self.timesync_rtts_ms.append((self.boot_s() - msg.ts1 * 1e-9) * 1000.0)
        elif mt == "ADSB_VEHICLE":
            self.vehicle.on_adsb(msg, now, self._vehicle_latlon())
        elif mt == "OBSTACLE_DISTANCE_3D":
            self.vehicle.on_obstacle_3d(msg, now)
        elif mt == "REQUEST_DATA_STREAM":
            self.stream_requests.append((link, msg.req_stream_id, msg.req_message_rate, msg.start_stop))
            streams.apply_request_data_stream(
                self.links[link].rates_hz, msg.req_stream_id, msg.req_message_rate, msg.start_stop
            )
        elif mt in ("PARAM_SET", "PARAM_REQUEST_READ"):
            name = msg.param_id if isinstance(msg.param_id, str) else msg.param_id.decode("ascii", "replace")
            name = name.rstrip("\x00")
            if mt == "PARAM_SET" and name in DEFAULT_PARAMS:
                self.vehicle.set_param(name, float(msg.param_value))
            value = self.vehicle.param_value(name)
            if value is not None:
                mav.param_value_send(
                    name.encode("ascii"), value, M.MAV_PARAM_TYPE_REAL32, len(DEFAULT_PARAMS), 0
                )
        elif mt == "COMMAND_LONG":
            self._command(msg, link, src, comp, now)

    def _command(self, msg, link: int, src: int, comp: int, now: float) -> None:
        mav = self.links[link].conn.mav
        params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
        self.commands.append((msg.command, src, comp, params))
        result = M.MAV_RESULT_UNSUPPORTED
        rates = self.links[link].rates_hz
        if msg.command == M.MAV_CMD_SET_MESSAGE_INTERVAL:
            self.interval_requests.append((int(msg.param1), float(msg.param2), int(msg.confirmation)))
            if self.ignore_interval_commands > 0:
                self.ignore_interval_commands -= 1
                return  # lost command: no ACK, the sender must retry
            mid, us = int(msg.param1), float(msg.param2)
            if us < 0:
                rates[mid] = 0.0
            elif us == 0:
                rates[mid] = self.DEFAULT_RATES_HZ.get(mid, 0.0)
            else:
                rates[mid] = 1e6 / us
            result = M.MAV_RESULT_ACCEPTED
        elif msg.command == M.MAV_CMD_REQUEST_MESSAGE:
            mid = int(msg.param1)
            known = mid in self.DEFAULT_RATES_HZ or mid == M.MAVLINK_MSG_ID_HEARTBEAT
            result = M.MAV_RESULT_ACCEPTED if known else M.MAV_RESULT_UNSUPPORTED
            mav.command_ack_send(msg.command, result, 0, 0, src, comp)
            if known:
                self._send_stream(self.links[link], mid, int(self.boot_s() * 1000), time.monotonic())
            return
        elif msg.command == M.MAV_CMD_COMPONENT_ARM_DISARM:
            if msg.param1 == 1:
                why = self.vehicle.arming_refusal(now)
                if why is not None:
                    self._statustext(M.MAV_SEVERITY_CRITICAL, f"Arm: {why}")
                    result = M.MAV_RESULT_FAILED
                else:
                    self.vehicle.armed = True
                    result = M.MAV_RESULT_ACCEPTED
            else:
                self.vehicle.armed = False
                result = M.MAV_RESULT_ACCEPTED
        elif (flown := self.flight.command(msg.command, params, self.vehicle.armed, now)) is not None:
            result = flown
        elif msg.command == M.MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN and msg.param1 == 1:
            mav.command_ack_send(msg.command, M.MAV_RESULT_ACCEPTED, 0, 0, src, comp)
            self._reboot()
            return
        mav.command_ack_send(msg.command, result, 0, 0, src, comp)

    def _reboot(self) -> None:
        """A reboot without dropping the sockets: clock from 0, default rates, no routes, new params."""
        self.reboots += 1
        self.vehicle.reboot()
        self.flight = FlightState()
        self.router.reset()
        self.t_start = time.monotonic()
        for ln in self.links:
            ln.rates_hz = dict(self._initial_rates)
            ln.last_ms.clear()
            ln.next_t.clear()
            ln.next_t["timesync"] = self.t_start + 0.5
