"""A pymavlink fake ArduPilot: replays attitude / gimbal / position telemetry on a MAVLink URL.

It behaves like the parts of ArduPilot Copter the bridge depends on (checked against SITL, see
``../shared/MAVLINK_ZENOH.md``): system 1 component 1, ``MAV_TYPE_QUADROTOR`` /
``MAV_AUTOPILOT_ARDUPILOTMEGA`` heartbeat at 1 Hz; ATTITUDE, GIMBAL_DEVICE_ATTITUDE_STATUS (flags
44, quaternion relative to the body like ArduPilot's servo mount), GLOBAL_POSITION_INT and
SYSTEM_TIME streamed at default rates that MAV_CMD_SET_MESSAGE_INTERVAL changes (answered with
COMMAND_ACK); MAV_CMD_REQUEST_MESSAGE answered; TIMESYNC requests answered with its boot time in
ns, and its own TIMESYNC request every 10 s. ``time_boot_ms`` starts at its own start.

Telemetry providers: a simulator scenario (``sim_fixtures.scenario``), a ``telemetry.csv``
(``t,roll,pitch,yaw,rollspeed,pitchspeed,yawspeed,gq_w,gq_x,gq_y,gq_z,lat,lon,alt,vn,ve,vd``), a
real SITL ``.tlog`` (vehicle traffic of system 1 component 1), or a built-in synthetic one.

Use it from tests (``FakeAutopilot(...).start()`` / ``.stop()``) or the command line
(``eyeinsky sim autopilot ...`` / ``python -m sim_fixtures.fake_autopilot ...``).
"""

from __future__ import annotations

import argparse
import collections
import contextlib
import logging
import math
import select
import socket
import threading
import time
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

from mavlink_bridge.mav import connect, mavlink2, mavutil
from mavlink_bridge.tlog import Sample, TlogError, read_tlog
from perception.types import Attitude, VehiclePosition

log = logging.getLogger(__name__)
M = mavlink2
ARDUPILOT_GIMBAL_FLAGS = (
    M.GIMBAL_DEVICE_FLAGS_ROLL_LOCK
    | M.GIMBAL_DEVICE_FLAGS_PITCH_LOCK
    | M.GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME
)  # 44, what SITL sends


class TelemetryError(ValueError):
    """A telemetry source could not be read (the message names the file and the problem)."""


# ----------------------------------------------------------------------------- providers
def telemetry_from_csv(path: str | Path) -> list[Sample]:
    """Read a ``telemetry.csv`` (the simulator's render layout; gimbal and position columns may be empty).

    Parsing is the runtime's own (``app.sources.telemetry``), so the fake autopilot replays exactly what
    ``eyeinsky run --telemetry`` would read; here a bad row is an error rather than a skipped line.
    """
    from common.errors import InputError
    from mavlink_bridge.telemetry_files import read_telemetry_csv

    try:
        atts, poss, warnings = read_telemetry_csv(path)
    except InputError as exc:
        raise TelemetryError(str(exc)) from None
    if warnings:
        raise TelemetryError(warnings[0])
    if not atts:
        raise TelemetryError(f"{path}: no telemetry rows")
    by_t = {p.timestamp: p for p in poss}
    return [(a, by_t.get(a.timestamp)) for a in atts]


def telemetry_from_tlog(path: str | Path, system_id: int = 1, component_id: int = 1) -> list[Sample]:
    """ATTITUDE (with the latest gimbal quaternion and position) from a MAVLink .tlog, t from 0
    (``mavlink_bridge.tlog.read_tlog``, its errors as :class:`TelemetryError`)."""
    try:
        return read_tlog(path, system_id, component_id)
    except TlogError as exc:
        raise TelemetryError(str(exc)) from None


def telemetry_from_scenario(name: str, seed: int = 0, rate_hz: float = 50.0) -> list[Sample]:
    """The simulator scenario's telemetry (``sc.telemetry(rate_hz)``)."""
    from sim_fixtures.scenario import get_scenario  # lazy: the simulator is a heavier import

    sc = get_scenario(name, seed=seed)
    return [(a, p) for a, p in sc.telemetry(rate_hz)]


def synthetic_telemetry(duration_s: float = 20.0, rate_hz: float = 50.0) -> list[Sample]:
    """Gentle oscillating attitude with a gimbal at -35 deg pitch over a fixed point (no simulator needed)."""
    from perception.geometry.rotations import gimbal_euler_to_quat

    out: list[Sample] = []
    for k in range(int(duration_s * rate_hz)):
        t = k / rate_hz
        roll, pitch = 0.05 * math.sin(0.7 * t), -0.04 + 0.03 * math.sin(0.5 * t)
        yaw = 0.3 * math.sin(0.2 * t)
        gq = gimbal_euler_to_quat(0.0, math.radians(-35.0) - pitch, 0.0)
        att = Attitude(
            t,
            roll,
            pitch,
            yaw,
            0.035 * math.cos(0.7 * t),
            0.015 * math.cos(0.5 * t),
            0.06 * math.cos(0.2 * t),
            gimbal_q=gq,
            gimbal_frame="body",
        )
        pos = VehiclePosition(t, 47.397742 + 1e-6 * t, 8.545594, 518.0, 30.0, 0.11, 0.0, 0.0)
        out.append((att, pos))
    return out


# ----------------------------------------------------------------------------- the fake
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


class FakeAutopilot:
    """Replays telemetry as an ArduPilot-like autopilot on ``url``, in a background thread."""

    DEFAULT_RATES_HZ = {
        M.MAVLINK_MSG_ID_ATTITUDE: 50.0,
        M.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS: 20.0,
        M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 10.0,
        M.MAVLINK_MSG_ID_SYSTEM_TIME: 1.0,
    }

    def __init__(
        self,
        url: str = "udpout:127.0.0.1:14551",
        samples: Sequence[Sample] | None = None,
        *,
        system_id: int = 1,
        component_id: int = 1,
        rates_hz: dict[int, float] | None = None,
        gimbal_flags: int = ARDUPILOT_GIMBAL_FLAGS,
        loop: bool = True,
        ignore_interval_commands: int = 0,
        timesync_request_interval_s: float = 10.0,
        clock_drift_ppm: float = 0.0,
        record_limit: int = 20000,
    ) -> None:
        self.url = url
        self.samples = list(samples) if samples is not None else synthetic_telemetry()
        if not self.samples:
            raise ValueError("no telemetry samples")
        self.system_id, self.component_id = system_id, component_id
        self.rates_hz = dict(self.DEFAULT_RATES_HZ if rates_hz is None else rates_hz)
        self.gimbal_flags = gimbal_flags
        self.loop = loop
        self.ignore_interval_commands = ignore_interval_commands
        self.timesync_request_interval_s = timesync_request_interval_s
        self.clock_rate = 1.0 + clock_drift_ppm * 1e-6
        self.interval_requests: list[tuple[int, float, int]] = []  # (msg id, interval us, confirmation)
        self.sent_attitudes: collections.deque[SentAttitude] = collections.deque(maxlen=record_limit)
        self.received: collections.Counter[tuple[str, int, int]] = collections.Counter()
        self.last_received: dict[str, object] = {}
        self.received_log: collections.deque = collections.deque(maxlen=record_limit)
        self.timesync_rtts_ms: list[float] = []
        self.commands: list[tuple[int, int, int, tuple[float, ...]]] = []  # (cmd, src, comp, params)
        self._stop = threading.Event()
        self._thread: threading.Thread | None = None
        self._ready = threading.Event()
        self._conn = None
        self._last_ms: dict[int, int] = {}
        self.error: BaseException | None = None
        self.t_start = 0.0
        self._dur = max(self.samples[-1][0].timestamp - self.samples[0][0].timestamp, 1e-3)

    # --- lifecycle
    def start(self, timeout: float = 5.0) -> FakeAutopilot:
        """Open the link and start streaming; returns once the socket is open."""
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
        """Stop streaming and close the socket (the link goes silent, like a killed autopilot)."""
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

    # --- thread
    def _run(self) -> None:
        try:
            self._conn = connect(self.url, self.system_id, self.component_id)
        except Exception as exc:
            self.error = exc
            self._ready.set()
            return
        self.t_start = time.monotonic()
        self._last_ms = {}
        self._ready.set()
        conn = self._conn
        next_t: dict[str, float] = collections.defaultdict(float)
        next_t["timesync"] = self.t_start + 0.5
        try:
            while not self._stop.is_set():
                now = time.monotonic()
                wake = min(
                    [next_t["hb"], next_t["timesync"] if self.timesync_request_interval_s > 0 else now + 1.0]
                    + [next_t[f"m{mid}"] for mid, r in self.rates_hz.items() if r > 0]
                )
                r, _, _ = select.select([conn.fd], [], [], max(0.0, min(0.02, wake - now)))
                if r and self._peer_closed(conn):
                    continue
                if r:
                    for _ in range(200):
                        try:
                            msg = conn.recv_msg()
                        except Exception:  # garbage on the wire
                            continue
                        if msg is None:
                            break
                        self._handle(msg)
                self._emit(time.monotonic(), next_t)
        except Exception as exc:
            # Recorded, not raised: an exception escaping a thread only prints a traceback while the
            # caller carries on; run_from_args polls ``error`` and reports it as a one-line failure.
            log.debug("fake autopilot on %s stopped", self.url, exc_info=True)
            self.error = exc
        finally:
            with contextlib.suppress(Exception):
                conn.close()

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

    def _emit(self, now: float, next_t: dict[str, float]) -> None:
        mav = self._conn.mav
        if now >= next_t["hb"]:
            next_t["hb"] = now + 1.0
            mav.heartbeat_send(
                M.MAV_TYPE_QUADROTOR,
                M.MAV_AUTOPILOT_ARDUPILOTMEGA,
                M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED | M.MAV_MODE_FLAG_STABILIZE_ENABLED,
                4,
                M.MAV_STATE_ACTIVE,
            )
        if self.timesync_request_interval_s > 0 and now >= next_t["timesync"]:
            next_t["timesync"] = now + self.timesync_request_interval_s
            mav.timesync_send(0, int(self.boot_s(now) * 1e9))
        boot = self.boot_s(now)
        boot_ms = int(boot * 1000.0)
        for mid, rate in self.rates_hz.items():
            key = f"m{mid}"
            if rate <= 0 or now < next_t[key]:
                continue
            # Keep the schedule (not now + period) so the mean rate is exact; resync after a stall.
            nt = next_t[key] + 1.0 / rate
            next_t[key] = nt if nt > now else now + 1.0 / rate
            if self._last_ms.get(mid) == boot_ms:
                continue  # catching up after a stall: an autopilot never stamps two samples alike
            self._last_ms[mid] = boot_ms
            self._send_stream(mid, boot_ms, now)

    def _send_stream(self, mid: int, boot_ms: int, now: float) -> bool:
        mav = self._conn.mav
        att, pos = self.sample_at(boot_ms / 1000.0)
        if mid == M.MAVLINK_MSG_ID_ATTITUDE:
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
        elif mid == M.MAVLINK_MSG_ID_HEARTBEAT:
            mav.heartbeat_send(M.MAV_TYPE_QUADROTOR, M.MAV_AUTOPILOT_ARDUPILOTMEGA, 0, 4, M.MAV_STATE_ACTIVE)
        else:
            return False
        return True

    def _handle(self, msg) -> None:
        mt = msg.get_type()
        if mt == "BAD_DATA":
            return
        src, comp = msg.get_srcSystem(), msg.get_srcComponent()
        self.received[(mt, src, comp)] += 1
        self.last_received[mt] = msg
        self.received_log.append((time.monotonic(), msg))
        mav = self._conn.mav
        if mt == "TIMESYNC":
            if msg.tc1 == 0:
                mav.timesync_send(int(self.boot_s() * 1e9), msg.ts1)
            else:
                self.timesync_rtts_ms.append((self.boot_s() - msg.ts1 * 1e-9) * 1000.0)
        elif mt == "COMMAND_LONG":
            if msg.target_system not in (0, self.system_id) or msg.target_component not in (
                0,
                self.component_id,
            ):
                return
            params = (msg.param1, msg.param2, msg.param3, msg.param4, msg.param5, msg.param6, msg.param7)
            self.commands.append((msg.command, src, comp, params))
            result = M.MAV_RESULT_UNSUPPORTED
            if msg.command == M.MAV_CMD_SET_MESSAGE_INTERVAL:
                self.interval_requests.append((int(msg.param1), float(msg.param2), int(msg.confirmation)))
                if self.ignore_interval_commands > 0:
                    self.ignore_interval_commands -= 1
                    return  # lost command: no ACK, the sender must retry
                mid, us = int(msg.param1), float(msg.param2)
                if us < 0:
                    self.rates_hz[mid] = 0.0
                elif us == 0:
                    self.rates_hz[mid] = self.DEFAULT_RATES_HZ.get(mid, 0.0)
                else:
                    self.rates_hz[mid] = 1e6 / us
                result = M.MAV_RESULT_ACCEPTED
            elif msg.command == M.MAV_CMD_REQUEST_MESSAGE:
                mid = int(msg.param1)
                known = mid in self.DEFAULT_RATES_HZ or mid == M.MAVLINK_MSG_ID_HEARTBEAT
                result = M.MAV_RESULT_ACCEPTED if known else M.MAV_RESULT_UNSUPPORTED
                mav.command_ack_send(msg.command, result, 0, 0, src, comp)
                if known:
                    self._send_stream(mid, int(self.boot_s() * 1000), time.monotonic())
                return
            mav.command_ack_send(msg.command, result, 0, 0, src, comp)


# ----------------------------------------------------------------------------- CLI
def add_arguments(parser: argparse.ArgumentParser) -> None:
    """Options of ``eyeinsky sim autopilot`` (and ``python -m sim_fixtures.fake_autopilot``)."""
    parser.add_argument(
        "--url",
        default="udpout:127.0.0.1:14551",
        help="pymavlink URL to serve on (default udpout:127.0.0.1:14551, what "
        "'eyeinsky run --mavlink udpin:127.0.0.1:14551' listens on)",
    )
    src = parser.add_mutually_exclusive_group()
    src.add_argument("--scenario", help="simulator scenario name (e.g. M2)")
    src.add_argument("--csv", type=Path, help="telemetry.csv to replay")
    src.add_argument("--tlog", type=Path, help="MAVLink .tlog to replay (system 1 component 1 traffic)")
    parser.add_argument("--seed", type=int, default=0, help="scenario seed")
    parser.add_argument(
        "--rate-hz", type=float, default=50.0, help="ATTITUDE rate before any interval request"
    )
    parser.add_argument("--sysid", type=int, default=1, help="system id (default 1)")
    parser.add_argument("--duration", type=float, default=None, help="stop after this many seconds")
    parser.add_argument("--no-loop", action="store_true", help="hold the last sample instead of looping")
    parser.add_argument(
        "--gimbal-flags",
        type=int,
        default=ARDUPILOT_GIMBAL_FLAGS,
        help="GIMBAL_DEVICE_ATTITUDE_STATUS flags (default 44, like ArduPilot)",
    )


def load_samples(args: argparse.Namespace) -> list[Sample]:
    """The telemetry the options select (synthetic when no source is given)."""
    if getattr(args, "csv", None):
        return telemetry_from_csv(args.csv)
    if getattr(args, "tlog", None):
        return telemetry_from_tlog(args.tlog)
    if getattr(args, "scenario", None):
        return telemetry_from_scenario(args.scenario, seed=args.seed, rate_hz=max(50.0, args.rate_hz))
    return synthetic_telemetry(rate_hz=max(50.0, args.rate_hz))


MAX_RATE_HZ = 1000.0  # above any real stream; bounds the sample table built from the rate
GIMBAL_FLAGS_MAX = 2**16 - 1  # GIMBAL_DEVICE_ATTITUDE_STATUS.flags is a uint16_t
# pymavlink URL forms that carry a host:port (the port must fit in 16 bits, 0 is not servable).
_NET_URL_PREFIXES = ("udp:", "udpin:", "udpout:", "udpbcast:", "tcp:", "tcpin:")


def _check_url(url: str) -> None:
    """Reject ``--url`` values that would only fail later, inside the streaming thread."""
    from common.errors import ConfigError

    prefix = next((p for p in _NET_URL_PREFIXES if url.startswith(p)), None)
    if prefix is None:
        # Anything else pymavlink opens as a serial device or a log *file* (not a link to serve).
        if url.startswith("/dev/") or url.upper().startswith("COM"):
            return
        raise ConfigError(
            f"--url must be udpout:, udpin:, udp:, udpbcast:, tcp: or tcpin:HOST:PORT or a serial device, "
            f"got {url!r}"
        )
    host, sep, port = url[len(prefix) :].rpartition(":")
    if not sep or not host or not port.isdigit() or not 1 <= int(port) <= 65535:
        raise ConfigError(f"--url needs HOST:PORT with a port in 1..65535, got {url!r}")


def validate_args(args: argparse.Namespace) -> None:
    """Check the options up front so a bad value is one clear error, never a thread traceback."""
    from common.errors import ConfigError

    rate = args.rate_hz
    if not (math.isfinite(rate) and 0 < rate <= MAX_RATE_HZ):
        raise ConfigError(f"--rate-hz must be in (0, {MAX_RATE_HZ:g}] Hz, got {rate}")
    if args.duration is not None and not (math.isfinite(args.duration) and args.duration > 0):
        raise ConfigError(f"--duration must be a finite number of seconds > 0, got {args.duration}")
    for flag, attr in (("--sysid", "sysid"), ("--compid", "compid")):
        v = getattr(args, attr, None)  # --compid is not an option today; checked if one is added
        if v is not None and not 1 <= v <= 255:
            raise ConfigError(f"{flag} must be in 1..255 (a MAVLink id byte, 0 is broadcast), got {v}")
    if not 0 <= args.gimbal_flags <= GIMBAL_FLAGS_MAX:
        raise ConfigError(
            f"--gimbal-flags must be in 0..{GIMBAL_FLAGS_MAX} (uint16), got {args.gimbal_flags}"
        )
    if args.seed < 0:
        raise ConfigError(f"--seed must be >= 0, got {args.seed}")
    _check_url(args.url)


def run_from_args(args: argparse.Namespace) -> int:
    """Run the fake autopilot until ``--duration`` elapses or Ctrl-C; 0 on success."""
    from common.errors import InputError

    validate_args(args)
    try:
        samples = load_samples(args)
    except (TelemetryError, ValueError) as exc:  # ValueError: unknown scenario name
        raise InputError(str(exc)) from None
    rates = dict(FakeAutopilot.DEFAULT_RATES_HZ)
    rates[M.MAVLINK_MSG_ID_ATTITUDE] = args.rate_hz
    fake = FakeAutopilot(
        args.url,
        samples,
        system_id=args.sysid,
        rates_hz=rates,
        gimbal_flags=args.gimbal_flags,
        loop=not args.no_loop,
    )

    def streaming_failed() -> InputError:
        return InputError(f"--url {args.url}: streaming failed: {fake.error}")

    try:
        fake.start()
    except RuntimeError as exc:
        # The thread may fail before start() returns (a send refused at once): same message as later.
        raise (streaming_failed() if fake.error is not None else InputError(str(exc))) from None
    span = samples[-1][0].timestamp - samples[0][0].timestamp
    print(
        f"fake autopilot: system {args.sysid} on {args.url}, {len(samples)} samples ({span:.1f} s), "
        f"ATTITUDE {args.rate_hz:g} Hz",
        flush=True,
    )
    try:
        end = None if args.duration is None else time.monotonic() + args.duration
        # Also leave when the streaming thread died: it used to fail silently and still exit 0.
        while fake.error is None and (end is None or time.monotonic() < end):
            time.sleep(0.05 if end is None else max(0.0, min(0.05, end - time.monotonic())))
    except KeyboardInterrupt:
        pass
    finally:
        fake.stop()
    if fake.error is not None:
        raise streaming_failed()
    print(
        f"fake autopilot: sent {len(fake.sent_attitudes)} ATTITUDE, received "
        f"{sum(fake.received.values())} messages",
        flush=True,
    )
    return 0


def main(argv: list[str] | None = None) -> int:
    """``python -m sim_fixtures.fake_autopilot``."""
    import sys

    from common.errors import EyeInSkyError

    parser = argparse.ArgumentParser(prog="fake_autopilot", description=__doc__.splitlines()[0])
    add_arguments(parser)
    try:
        return run_from_args(parser.parse_args(argv))
    except EyeInSkyError as exc:
        print(f"fake_autopilot: error: {exc}", file=sys.stderr)
        return 1


if __name__ == "__main__":
    raise SystemExit(main())
