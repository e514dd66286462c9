"""Record new real-attitude logs for ``sim_fixtures/sitl_logs`` from ArduPilot Copter SITL.

``python -m sim_fixtures.sitl_record --arducopter PATH/build/sitl/bin/arducopter fast_yaw gimbal_sweep``
starts SITL (QUAD/PLUS, a servo gimbal: ``MNT1_TYPE=1``, tilt on servo 6, pan on servo 7) and a
pymavlink companion on its SERIAL0 (TCP 5760) inside one network namespace (``unshare -rn``,
loopback only). The companion (system 255, component 191, a 1 Hz onboard-controller heartbeat) asks
for ATTITUDE 50 Hz, ATTITUDE_QUATERNION 50 Hz, GIMBAL_DEVICE_ATTITUDE_STATUS 20 Hz,
GLOBAL_POSITION_INT 10 Hz and SYSTEM_TIME 1 Hz, arms in GUIDED, takes off to 30 m and flies each named
manoeuvre (``sim_fixtures.sitl_manoeuvres``) as one segment: ``<log>.tlog`` (every frame on the link
both ways, pymavlink's tlog format) and ``<log>.events.json`` (what was commanded when: ``t_seg``,
``time_boot_ms`` of the last ATTITUDE, the COMMAND_ACK result). Then it lands. Files are written
under a temporary name and renamed, so an interrupted run leaves no torn log.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import struct
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from mavlink_bridge.mav import mavutil
from sim_fixtures.sitl_manoeuvres import LOG_NAMES, MANOEUVRES

M = mavutil.mavlink
COMPANION_SYSID, COMPANION_COMPID = 255, 191
# message id -> rate (Hz) asked with MAV_CMD_SET_MESSAGE_INTERVAL, as for the earlier logs.
INTERVALS_HZ = {
    M.MAVLINK_MSG_ID_ATTITUDE: 50.0,
    M.MAVLINK_MSG_ID_ATTITUDE_QUATERNION: 50.0,
    M.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS: 20.0,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT: 10.0,
    M.MAVLINK_MSG_ID_SYSTEM_TIME: 1.0,
}
# Asked at each segment's start, so every log holds the vehicle's version, home and gimbal manager.
SEGMENT_REQUESTS = (
    M.MAVLINK_MSG_ID_AUTOPILOT_VERSION,
    M.MAVLINK_MSG_ID_HOME_POSITION,
    M.MAVLINK_MSG_ID_GIMBAL_MANAGER_INFORMATION,
)
# Servo mount: tilt on servo 6 (function 7), pan on servo 7 (function 6), no roll servo; its angle
# ranges are ArduPilot's defaults, written out so that the log does not depend on them.
MOUNT_PARAMS = {
    "MNT1_TYPE": 1,
    "SERVO6_FUNCTION": 7,
    "SERVO7_FUNCTION": 6,
    "MNT1_PITCH_MIN": -90,
    "MNT1_PITCH_MAX": 20,
    "MNT1_YAW_MIN": -180,
    "MNT1_YAW_MAX": 180,
}
GUIDED, LAND = 4, 9
TAKEOFF_ALT_M = 30.0
_INSIDE = "EYEINSKY_SITL_RECORD_IN_NETNS"


class RecordError(RuntimeError):
    """The flight could not be flown (the message says where it stopped)."""


def _nan_to_none(values) -> list[float | None]:
    return [None if isinstance(v, float) and math.isnan(v) else v for v in values]


def _wrap_deg(a: float) -> float:
    return (a + 180.0) % 360.0 - 180.0


class Segment:
    """One log being written: the tlog frames and the events, renamed into place on ``close``."""

    def __init__(self, out_dir: Path, name: str, boot_ms: int) -> None:
        self.tlog = out_dir / f"{name}.tlog"
        self.events_path = out_dir / f"{name}.events.json"
        self._tmp = self.tlog.with_suffix(".tlog.part")
        self.file = open(self._tmp, "wb")  # noqa: SIM115 - closed in close()
        self.t0 = time.time()
        self.events: list[dict[str, Any]] = []
        self.event("segment_start", boot_ms)

    def write(self, msg, sent: bool) -> None:
        # pymavlink's tlog frame: big-endian microseconds, then the packet; like MAVProxy, the low
        # bits tell our own frames (1) from received ones (0).
        usec = (int(time.time() * 1e6) & ~3) | int(sent)
        self.file.write(struct.pack(">Q", usec) + msg.get_msgbuf())

    def event(self, what: str, boot_ms: int, **extra: Any) -> None:
        now = time.time()
        self.events.append(
            {"t_host": round(now, 3), "t_seg": round(now - self.t0, 2), "time_boot_ms": boot_ms, "what": what}
            | extra
        )

    def close(self, boot_ms: int) -> None:
        self.event("segment_end", boot_ms)
        self.file.close()
        os.replace(self._tmp, self.tlog)
        tmp = self.events_path.with_suffix(".json.part")
        tmp.write_text(json.dumps(self.events, indent=1) + "\n")
        os.replace(tmp, self.events_path)


class Companion:
    """The pymavlink companion: link, heartbeat, commands with their ACKs, and the operator actions
    the manoeuvre scripts use (``sim_fixtures.sitl_manoeuvres.Operator``)."""

    def __init__(self, url: str, connect_timeout_s: float = 60.0) -> None:
        deadline = time.monotonic() + connect_timeout_s
        while True:
            try:
                self.conn = mavutil.mavlink_connection(
                    url, source_system=COMPANION_SYSID, source_component=COMPANION_COMPID
                )
                break
            except OSError as e:  # SITL not listening yet
                if time.monotonic() > deadline:
                    raise RecordError(f"{url}: no SITL to connect to ({e})") from e
                time.sleep(0.5)
        self.conn.mav.set_send_callback(self._sent)
        self.segment: Segment | None = None
        self.attitude = None
        self.position = None
        self.heartbeat = None
        self.statustexts: list[str] = []
        self._next_hb = 0.0
        self._setpoint: tuple[float, float, float] | None = None
        self._next_setpoint_ms = 0
        self._yaw_target: float | None = None

    # -- link -----------------------------------------------------------------
    def _sent(self, msg) -> None:
        if self.segment is not None:
            self.segment.write(msg, sent=True)

    @property
    def boot_ms(self) -> int:
        return int(self.attitude.time_boot_ms) if self.attitude is not None else 0

    def _poll(self, timeout: float = 0.01):
        now = time.monotonic()
        if now >= self._next_hb:
            self._next_hb = now + 1.0
            self.conn.mav.heartbeat_send(M.MAV_TYPE_ONBOARD_CONTROLLER, M.MAV_AUTOPILOT_INVALID, 0, 0, 0)
        msg = self.conn.recv_match(blocking=True, timeout=timeout)
        if msg is None or msg.get_type() == "BAD_DATA":
            return None
        if self.segment is not None:
            self.segment.write(msg, sent=False)
        if msg.get_srcSystem() == 1 and msg.get_srcComponent() == 1:
            mt = msg.get_type()
            if mt == "ATTITUDE":
                self.attitude = msg
                self._stream_setpoint()
            elif mt == "GLOBAL_POSITION_INT":
                self.position = msg
            elif mt == "HEARTBEAT":
                self.heartbeat = msg
            elif mt == "STATUSTEXT":
                self.statustexts.append(msg.text)
                print(f"  SITL: {msg.text}", flush=True)
        return msg

    def pump_until(self, done, timeout_s: float, what: str):
        """Read the link until ``done(msg)`` is true (returns that message); wall-clock timeout."""
        deadline = time.monotonic() + timeout_s
        while time.monotonic() < deadline:
            msg = self._poll()
            if msg is not None and done(msg):
                return msg
        raise RecordError(f"timed out after {timeout_s:g} s waiting for {what}")

    def event(self, what: str, **extra: Any) -> None:
        if self.segment is not None:
            self.segment.event(what, self.boot_ms, **extra)

    def command(self, cmd: int, *params: float, timeout_s: float = 5.0, log: bool = True) -> int:
        """COMMAND_LONG to the autopilot; the COMMAND_ACK result (logged as an event)."""
        p = list(params) + [0.0] * (7 - len(params))
        t = time.monotonic()
        self.conn.mav.command_long_send(1, 1, cmd, 0, *p)
        ack = self.pump_until(
            lambda m: m.get_type() == "COMMAND_ACK" and m.command == cmd, timeout_s, f"ACK of {cmd}"
        )
        name = M.enums["MAV_CMD"][cmd].name
        if log:
            self.event(
                f"cmd {name}",
                params=_nan_to_none(p),
                ack=M.enums["MAV_RESULT"][ack.result].name,
                ack_latency_ms=round((time.monotonic() - t) * 1000.0, 1),
            )
        return int(ack.result)

    def set_intervals(self) -> None:
        for mid, hz in INTERVALS_HZ.items():
            result = self.command(M.MAV_CMD_SET_MESSAGE_INTERVAL, mid, 1e6 / hz, log=False)
            if result != M.MAV_RESULT_ACCEPTED:
                raise RecordError(f"SET_MESSAGE_INTERVAL {mid} at {hz:g} Hz refused ({result})")

    def param(self, name: str) -> float:
        self.conn.mav.param_request_read_send(1, 1, name.encode("ascii"), -1)
        msg = self.pump_until(
            lambda m: m.get_type() == "PARAM_VALUE" and m.param_id.rstrip("\x00") == name, 5.0, name
        )
        return float(msg.param_value)

    # -- flight ---------------------------------------------------------------
    def arm_and_take_off(self, alt_m: float = TAKEOFF_ALT_M, timeout_s: float = 240.0) -> None:
        """GUIDED, arm (retried while the EKF and GPS settle), take off, wait for the altitude."""
        self.pump_until(lambda m: self.attitude is not None, 30.0, "the first ATTITUDE")
        deadline = time.monotonic() + timeout_s
        while True:
            self.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, GUIDED, log=False)
            if self.command(M.MAV_CMD_COMPONENT_ARM_DISARM, 1, log=False) == M.MAV_RESULT_ACCEPTED:
                break
            if time.monotonic() > deadline:
                raise RecordError(f"not armable after {timeout_s:g} s: {self.statustexts[-3:]}")
            self.hold(2.0)
        if self.command(M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, alt_m, log=False) != M.MAV_RESULT_ACCEPTED:
            raise RecordError("take-off refused")
        self.pump_until(
            lambda m: self.position is not None and self.position.relative_alt > (alt_m - 1.0) * 1000,
            90.0,
            f"{alt_m:g} m",
        )
        self.hold(3.0)

    def land(self, timeout_s: float = 120.0) -> None:
        self.command(M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, LAND, log=False)
        self.pump_until(
            lambda m: (
                self.heartbeat is not None and not self.heartbeat.base_mode & M.MAV_MODE_FLAG_SAFETY_ARMED
            ),
            timeout_s,
            "disarm after landing",
        )

    def fly_segment(self, out_dir: Path, name: str, manoeuvre) -> Segment:
        """One log: the segment's requests, the manoeuvre, the tlog and events renamed into place."""
        self.segment = Segment(out_dir, name, self.boot_ms)
        self.command(M.MAV_CMD_DO_SEND_BANNER)
        for mid in SEGMENT_REQUESTS:
            self.command(M.MAV_CMD_REQUEST_MESSAGE, mid)
        manoeuvre(self)
        seg, self.segment = self.segment, None
        seg.close(self.boot_ms)
        return seg

    # -- sitl_manoeuvres.Operator ----------------------------------------------
    def hold(self, seconds: float) -> None:
        end = self.boot_ms + int(seconds * 1000)
        self.pump_until(lambda m: self.boot_ms >= end, seconds * 5 + 10, f"{seconds:g} s of vehicle time")

    def yaw(self, angle_deg: float, rate_deg_s: float, direction: int) -> None:
        here = math.degrees(self.attitude.yaw)
        self._yaw_target = here + direction * angle_deg
        self.command(M.MAV_CMD_CONDITION_YAW, angle_deg, rate_deg_s, direction, 1)

    def wait_yaw_reached(self, timeout_s: float) -> None:
        target = self._yaw_target

        def reached(m) -> bool:
            a = self.attitude
            return abs(_wrap_deg(math.degrees(a.yaw) - target)) < 2.0 and abs(math.degrees(a.yawspeed)) < 3.0

        end = self.boot_ms + int(timeout_s * 1000)
        self.pump_until(lambda m: reached(m) or self.boot_ms >= end, timeout_s * 5 + 10, "the heading")
        self.event("yaw reached" if reached(None) else "yaw not reached")

    def fly(self, v_north: float, v_east: float, yaw_rate_deg_s: float, seconds: float) -> None:
        self._setpoint = (v_north, v_east, math.radians(yaw_rate_deg_s))
        self.event("velocity", v_ned=[v_north, v_east, 0.0], yaw_rate_deg_s=yaw_rate_deg_s)
        self._next_setpoint_ms = 0
        self.hold(seconds)
        self._setpoint = None  # the last setpoint holds (ArduPilot stops after 3 s without one)

    def _stream_setpoint(self) -> None:
        if self._setpoint is None or self.boot_ms < self._next_setpoint_ms:
            return
        self._next_setpoint_ms = self.boot_ms + 100
        vn, ve, yaw_rate = self._setpoint
        mask = (
            M.POSITION_TARGET_TYPEMASK_X_IGNORE
            | M.POSITION_TARGET_TYPEMASK_Y_IGNORE
            | M.POSITION_TARGET_TYPEMASK_Z_IGNORE
            | M.POSITION_TARGET_TYPEMASK_AX_IGNORE
            | M.POSITION_TARGET_TYPEMASK_AY_IGNORE
            | M.POSITION_TARGET_TYPEMASK_AZ_IGNORE
            | M.POSITION_TARGET_TYPEMASK_YAW_IGNORE
        )
        self.conn.mav.set_position_target_local_ned_send(
            self.boot_ms, 1, 1, M.MAV_FRAME_LOCAL_NED, mask, 0, 0, 0, vn, ve, 0, 0, 0, 0, 0, yaw_rate
        )

    def gimbal_angle(self, pitch_deg: float, yaw_deg: float) -> None:
        nan = float("nan")
        self.command(M.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, pitch_deg, yaw_deg, nan, nan, 0, 0, 0)

    def gimbal_rate(self, pitch_deg_s: float, yaw_deg_s: float) -> None:
        nan = float("nan")
        self.command(M.MAV_CMD_DO_GIMBAL_MANAGER_PITCHYAW, nan, nan, pitch_deg_s, yaw_deg_s, 0, 0, 0)


def _ardupilot_tree(arducopter: Path) -> Path:
    for parent in arducopter.resolve().parents:
        if (parent / "Tools" / "autotest" / "default_params" / "copter.parm").is_file():
            return parent
    raise RecordError(f"{arducopter}: not inside an ArduPilot tree (no Tools/autotest/default_params)")


def start_sitl(arducopter: Path, work: Path) -> subprocess.Popen:
    """SITL in ``work`` (its eeprom, logs and console output), with the mount's parameters."""
    tree = _ardupilot_tree(arducopter)
    work.mkdir(parents=True, exist_ok=True)
    for stale in ("eeprom.bin",):  # parameters from an earlier run would override the defaults
        (work / stale).unlink(missing_ok=True)
    mount = (work / "mount.parm").resolve()
    mount.write_text("".join(f"{k} {v}\n" for k, v in MOUNT_PARAMS.items()))
    defaults = f"{tree / 'Tools/autotest/default_params/copter.parm'},{mount}"
    argv = [str(arducopter), "--model", "+", "--speedup", "1", "--defaults", defaults, "-I0"]
    print("starting", " ".join(argv), flush=True)
    out = open(work / "arducopter.out", "wb")  # noqa: SIM115 - the child holds it
    return subprocess.Popen(argv, cwd=work, stdout=out, stderr=subprocess.STDOUT)


def record(args: argparse.Namespace) -> list[Segment]:
    """Start SITL (unless ``--connect``), fly the manoeuvres, land; the segments written."""
    out_dir = Path(args.out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    sitl = None if args.connect else start_sitl(Path(args.arducopter), Path(args.work))
    try:
        comp = Companion(args.connect or "tcp:127.0.0.1:5760")
        comp.pump_until(lambda m: m.get_type() == "HEARTBEAT" and m.get_srcSystem() == 1, 60.0, "the vehicle")
        comp.set_intervals()
        comp.pump_until(lambda m: comp.attitude is not None, 10.0, "ATTITUDE")
        if sitl is not None:  # a SITL started elsewhere (--connect) is its operator's business
            for k, v in MOUNT_PARAMS.items():
                if (got := comp.param(k)) != v:
                    raise RecordError(f"{k} is {got:g}, not {v}")
        comp.arm_and_take_off()
        segments = []
        for name in args.manoeuvres:
            log = LOG_NAMES[name]
            print(f"flying {name} -> {log}", flush=True)
            segments.append(comp.fly_segment(out_dir, log, MANOEUVRES[name]))
            comp.hold(3.0)
        comp.land()
        return segments
    finally:
        if sitl is not None:
            sitl.terminate()
            sitl.wait(10)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(
        prog="python -m sim_fixtures.sitl_record",
        description=__doc__.split("\n\n")[0],
        formatter_class=argparse.ArgumentDefaultsHelpFormatter,
    )
    ap.add_argument("manoeuvres", nargs="+", choices=sorted(MANOEUVRES), help="what to fly, in order")
    ap.add_argument("--arducopter", help="SITL binary (ArduPilot's build/sitl/bin/arducopter)")
    ap.add_argument("--connect", help="fly a SITL that already runs (a pymavlink URL) instead")
    ap.add_argument("--out-dir", default="work/sitl_logs", help="where the .tlog and .events.json go")
    ap.add_argument("--work", default="work/sitl_run", help="SITL's working directory")
    ap.add_argument(
        "--no-netns", action="store_true", help="run in this network namespace (default: a new one)"
    )
    args = ap.parse_args(argv)
    if not args.arducopter and not args.connect:
        ap.error("give --arducopter (or --connect to an already running SITL)")
    if not args.no_netns and not os.environ.get(_INSIDE) and not args.connect:
        from sim_fixtures.netns import isolated_argv, netns_available

        if not netns_available():
            ap.error("unshare -rn is not available here: pass --no-netns to run in this namespace")
        env = {**os.environ, _INSIDE: "1"}
        cmd = isolated_argv([sys.executable, "-m", "sim_fixtures.sitl_record", *(argv or sys.argv[1:])])
        return subprocess.call(cmd, env=env)
    try:
        segments = record(args)
    except RecordError as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    for seg in segments:
        print(f"wrote {seg.tlog} ({seg.tlog.stat().st_size / 1e6:.2f} MB) and {seg.events_path}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
