"""Check the companion against ArduPilot SITL (or the fake autopilot) and print a pass/fail table.

Run it through ``scripts/sitl_check.sh`` (which puts it in its own network namespace); what each
row means is in docs/SITL.md. Everything talks over 127.0.0.1 only.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO))

from mavlink_bridge.mav import mavlink2 as M  # noqa: E402
from sim_fixtures.autopilot.peer import Peer  # noqa: E402

AP, CAM = (1, 1), (1, 100)
SERIAL0, SERIAL1, GCS_UDP = 5760, 5762, 14550
PARAMS = {"PRX1_TYPE": 2, "ADSB_TYPE": 1, "AVD_ENABLE": 0}


class Checks:
    def __init__(self) -> None:
        self.rows: list[tuple[str, str, str]] = []

    def add(self, name: str, ok: bool | None, detail: str) -> None:
        self.rows.append((name, "n/a" if ok is None else ("PASS" if ok else "FAIL"), detail))
        print(f"  {name}: {self.rows[-1][1]} ({detail})", flush=True)

    def table(self) -> str:
        w = max(len(r[0]) for r in self.rows)
        lines = [f"{'check':<{w}}  result  detail", f"{'-' * w}  ------  ------"]
        lines += [f"{n:<{w}}  {r:<6}  {d}" for n, r, d in self.rows]
        return "\n".join(lines)

    def passed(self) -> bool:
        return all(r[1] == "PASS" for r in self.rows)


def start_autopilot(args, work: Path, log) -> subprocess.Popen:
    if args.fake:
        cmd = [
            sys.executable, "-m", "sim_fixtures.fake_autopilot",
            "--tlog", str(REPO / "sim_fixtures/sitl_logs/a_hover.tlog"),
            "--url", f"tcpin:127.0.0.1:{SERIAL0}", "--serial", f"tcpin:127.0.0.1:{SERIAL1}",
        ] + [a for k, v in PARAMS.items() for a in ("--param", f"{k}={v}")]  # fmt: skip
    else:
        extra = work / "eyeinsky.parm"
        extra.write_text("".join(f"{k} {v}\n" for k, v in PARAMS.items()))
        defaults = args.defaults or str(
            Path(args.arducopter).resolve().parents[3] / "Tools/autotest/default_params/copter.parm"
        )
        cmd = [args.arducopter, "--model", "+", "--speedup", "1", "-I0", "--defaults", f"{defaults},{extra}"]
    return subprocess.Popen(
        cmd, cwd=work, stdout=log, stderr=subprocess.STDOUT, env={**os.environ, "PYTHONPATH": str(REPO)}
    )


def connect_gcs(timeout: float) -> Peer | None:
    """The QGC-like client on SERIAL0 (SITL boots once a client is connected there)."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        try:
            gcs = Peer(f"tcp:127.0.0.1:{SERIAL0}")
        except OSError:
            time.sleep(0.5)
            continue
        if gcs.wait(
            "HEARTBEAT",
            max(1.0, end - time.monotonic()),
            lambda m: (m.get_srcSystem(), m.get_srcComponent()) == AP,
        ):
            # What MAVProxy and QGC do on their link: every stream at 4 Hz (also DISTANCE_SENSOR, ADS-B).
            gcs.conn.mav.request_data_stream_send(*AP, M.MAV_DATA_STREAM_ALL, 4, 1)
            return gcs
        gcs.close()
    return None


def pump(peers: list[Peer], seconds: float) -> None:
    end = time.monotonic() + seconds
    while time.monotonic() < end:
        for p in peers:
            p.pump(0.03)


def wait_until(peers: list[Peer], pred, timeout: float) -> bool:
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        pump(peers, 0.2)
    return bool(pred())


def from_src(p: Peer, mtype: str, src) -> list:
    return p.of(mtype, src)


def bridge_status(summary_path: Path) -> dict | None:
    """The bridge status (the dict with 'intervals') wherever summary.json holds it."""
    try:
        data = json.loads(summary_path.read_text())
    except (OSError, ValueError):
        return None
    stack = [data]
    while stack:
        d = stack.pop()
        if isinstance(d, dict):
            if isinstance(d.get("intervals"), dict):
                return d
            stack.extend(d.values())
        elif isinstance(d, list):
            stack.extend(d)
    return None


def metres(lat1, lon1, lat2, lon2) -> float:
    dn = math.radians(lat2 - lat1) * 6371000.0
    de = math.radians(lon2 - lon1) * 6371000.0 * math.cos(math.radians(lat1))
    return math.hypot(dn, de)


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("arducopter", nargs="?", help="path to ArduPilot's build/sitl/bin/arducopter")
    ap.add_argument("--fake", action="store_true", help="check against the fake autopilot instead of SITL")
    ap.add_argument(
        "--defaults", help="SITL defaults file (default: Tools/autotest/default_params/copter.parm)"
    )
    ap.add_argument("--work", required=True, help="scratch directory (SITL's eeprom and logs, the run)")
    ap.add_argument("--scenario", default="M2", help="simulated scenario the companion renders")
    args = ap.parse_args()
    if not args.fake and not (args.arducopter and os.access(args.arducopter, os.X_OK)):
        ap.error("give the path of an executable arducopter (or --fake)")
    work = Path(args.work)
    work.mkdir(parents=True, exist_ok=True)
    cfg = work / "companion.yaml"
    # The scenario's mount, not the link's gimbal: a SITL mount left at its default looks at the ground.
    cfg.write_text(
        "mavlink:\n  send_adsb: true\n  send_obstacle_distance_3d: true\n"
        "source:\n  sim_link_gimbal: scenario\n"
    )
    checks = Checks()
    log = open(work / "autopilot.log", "w")  # noqa: SIM115
    comp_log = open(work / "companion.log", "w")  # noqa: SIM115
    procs: list[subprocess.Popen] = []
    print(f"sitl_check: {'fake autopilot' if args.fake else args.arducopter}, work dir {work}", flush=True)
    autopilot = start_autopilot(args, work, log)
    procs.append(autopilot)
    udp = Peer(f"udpin:127.0.0.1:{GCS_UDP}")  # QGC's UDP port: the companion's ADS-B endpoint
    companion = None
    try:
        gcs = connect_gcs(60.0)
        if gcs is None:
            checks.add("autopilot heartbeat", False, "no HEARTBEAT on SERIAL0 within 60 s")
            return finish(checks)
        companion = subprocess.Popen(
            [
                sys.executable,
                "-m",
                "app.cli",
                "run",
                "--source",
                f"sim:{args.scenario}",
                "--duration",
                "30",  # the scenario's own length; a flown scene starts over when it ends
                "--mavlink",
                f"tcp:127.0.0.1:{SERIAL1}",
                "--mavlink-gcs",
                f"udpout:127.0.0.1:{GCS_UDP}",
                "--config",
                str(cfg),
                "--out",
                str(work / "run"),
                "--no-video",
                "--no-progress",
            ],  # fmt: skip
            cwd=REPO,
            stdout=comp_log,
            stderr=subprocess.STDOUT,
            env={**os.environ, "PYTHONPATH": str(REPO)},
        )
        procs.append(companion)
        peers = [gcs, udp]
        seen = wait_until(peers, lambda: from_src(gcs, "HEARTBEAT", CAM), 60.0)
        checks.add(
            "camera seen", seen, "HEARTBEAT from 1/100 on SERIAL0" if seen else "no camera heartbeat in 60 s"
        )
        ack = gcs.command(CAM, M.MAV_CMD_REQUEST_MESSAGE, M.MAVLINK_MSG_ID_CAMERA_INFORMATION)
        info = gcs.wait("CAMERA_INFORMATION", 3.0)
        if info is None:
            checks.add(
                "stream advertised",
                False,
                f"CAMERA_INFORMATION not received (ACK {getattr(ack, 'result', None)})",
            )
        else:
            has_stream = bool(info.flags & M.CAMERA_CAP_FLAGS_HAS_VIDEO_STREAM)
            checks.add(
                "stream advertised",
                True,
                f"CAMERA_INFORMATION flags {info.flags}, "
                f"video stream {'yes' if has_stream else 'not configured'}",
            )
        gcs.command(AP, M.MAV_CMD_DO_SET_MODE, M.MAV_MODE_FLAG_CUSTOM_MODE_ENABLED, 4)  # GUIDED
        armed, why = False, ""
        end = time.monotonic() + 90.0
        while time.monotonic() < end and not armed:
            a = gcs.command(AP, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
            armed = a is not None and a.result == M.MAV_RESULT_ACCEPTED
            if not armed:
                texts = [m.text for m in gcs.of("STATUSTEXT")]
                why = texts[-1] if texts else f"ACK {getattr(a, 'result', None)}"
                pump(peers, 2.0)
        prx = [m.text for m in gcs.of("STATUSTEXT") if "PRX" in m.text]
        checks.add(
            "armed with PRX1_TYPE=2",
            armed,
            "ACCEPTED" + (f" (earlier: {prx[-1]})" if prx else "") if armed else why,
        )
        # Targets first, on the ground: the world is anchored where the vehicle was first, so the
        # camera sees the scenario as designed there (a climb or a turn can take them out of view).
        pump(peers, 10.0)
        tis = from_src(gcs, "CAMERA_TRACKING_IMAGE_STATUS", CAM)
        active = [m for m in tis if m.tracking_status & M.CAMERA_TRACKING_STATUS_FLAGS_ACTIVE]
        checks.add("tracking status", bool(tis), f"{len(tis)} messages, {len(active)} ACTIVE")
        # The vehicle's first fix: SITL sends GLOBAL_POSITION_INT at 0, 0 until the EKF has an origin.
        home = next((m for m in gcs.of("GLOBAL_POSITION_INT") if m.lat or m.lon), None)
        adsb = udp.of("ADSB_VEHICLE")
        if adsb and home is not None:
            far = max(metres(home.lat * 1e-7, home.lon * 1e-7, m.lat * 1e-7, m.lon * 1e-7) for m in adsb)
            checks.add(
                "targets on the map",
                far < 10000.0,
                f"{len(adsb)} ADSB_VEHICLE on UDP {GCS_UDP}, farthest {far:.0f} m from the vehicle",
            )
        else:
            checks.add("targets on the map", False, f"{len(adsb)} ADSB_VEHICLE on UDP {GCS_UDP}")
        ds = gcs.of("DISTANCE_SENSOR")
        ok = bool(ds) and all(m.current_distance <= m.max_distance and m.max_distance >= 60000 for m in ds)
        checks.add(
            "obstacles in range",
            ok,
            f"{len(ds)} DISTANCE_SENSOR, max {sorted({m.max_distance for m in ds})} cm",
        )
        took_off = yawed = False
        if armed:
            # ArduPilot disarms on the ground after DISARM_DELAY (10 s, seen) while the targets are
            # watched: arm again right before the take-off.
            gcs.command(AP, M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
            gcs.command(AP, M.MAV_CMD_NAV_TAKEOFF, 0, 0, 0, 0, 0, 0, 30.0)
            took_off = wait_until(
                peers, lambda: any(m.relative_alt > 25000 for m in gcs.of("GLOBAL_POSITION_INT")), 60.0
            )
            atts = gcs.of("ATTITUDE")
            yaw0 = atts[-1].yaw if atts else 0.0
            gcs.command(AP, M.MAV_CMD_CONDITION_YAW, 90, 20, 1, 1)

            def turned() -> float:
                a2 = gcs.of("ATTITUDE")
                return (
                    abs(math.degrees((a2[-1].yaw - yaw0 + math.pi) % (2 * math.pi) - math.pi)) if a2 else 0.0
                )

            yawed = wait_until(peers, lambda: turned() >= 80.0, 20.0)
        checks.add(
            "took off, yawed",
            took_off and yawed,
            f"altitude {'> 25 m' if took_off else 'not reached'}, "
            f"yaw {'turned 90 deg' if yawed else 'did not turn'}",
        )
        # Relink: kill SITL hard, start it again, wait for the companion's camera to come back.
        autopilot.send_signal(signal.SIGKILL)
        autopilot.wait(10)
        gcs.close()
        t_kill = time.monotonic()
        autopilot = start_autopilot(args, work, log)
        procs.append(autopilot)
        gcs = connect_gcs(30.0)
        back = gcs is not None and wait_until([gcs, udp], lambda: from_src(gcs, "HEARTBEAT", CAM), 15.0)
        checks.add(
            "relink after SITL restart",
            back,
            f"camera heartbeat again {time.monotonic() - t_kill:.1f} s after kill -9"
            if back
            else "no camera heartbeat within 15 s",
        )
        if gcs is not None:
            pump([gcs, udp], 4.0)
    finally:
        if companion is not None and companion.poll() is None:
            companion.send_signal(signal.SIGINT)  # the run finalises its outputs and summary.json
            try:
                companion.wait(30)
            except subprocess.TimeoutExpired:
                companion.kill()
        for p in procs:
            if p.poll() is None:
                p.kill()
                p.wait(10)
        udp.close()
    st = bridge_status(work / "run" / "summary.json")
    if st is None:
        checks.add(
            "intervals accepted", None, "no bridge status in summary.json (this build does not write it)"
        )
        checks.add("rates held", None, "no bridge status in summary.json")
    else:
        iv = st["intervals"]
        checks.add(
            "intervals accepted",
            all(v.get("state") == "accepted" for v in iv.values()),
            ", ".join(f"{k} {v.get('state')}" for k, v in iv.items()),
        )
        att = iv.get("ATTITUDE", {})
        hz = att.get("received_hz")
        checks.add(
            "rates held",
            hz is not None and hz >= 0.5 * att.get("rate_hz", 50.0),
            f"ATTITUDE {hz} of {att.get('rate_hz')} Hz, re-requested {att.get('rerequests')} times",
        )
    return finish(checks)


def finish(checks: Checks) -> int:
    print()
    print(checks.table())
    print("\nALL PASS" if checks.passed() else "\nSOME CHECKS DID NOT PASS")
    return 0 if checks.passed() else 1


if __name__ == "__main__":
    raise SystemExit(main())
