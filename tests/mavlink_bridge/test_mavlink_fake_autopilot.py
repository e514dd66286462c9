"""The fake autopilot: telemetry providers, command answers, and its command line."""

from __future__ import annotations

import argparse
import subprocess
import sys
import time

import pytest

from app.errors import InputError
from mavlink_bridge.bridge import MavlinkBridge
from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.mav import connect
from mavlink_bridge.mav import mavlink2 as M
from mavlink_bridge.testing import ListBuffer, free_udp_port, wait_for
from sim_fixtures import fake_autopilot as fa

CSV = """t,roll,pitch,yaw,rollspeed,pitchspeed,yawspeed,gq_w,gq_x,gq_y,gq_z,lat,lon,alt,vn,ve,vd
0.00,0.10,0.20,0.30,0.01,0.02,0.03,1,0,0,0,47.1,8.2,500.0,1.0,2.0,-0.5
0.02,0.11,0.21,0.31,0.01,0.02,0.03,,,,,47.1,8.2,500.5,1.0,2.0,-0.5
0.04,0.12,0.22,0.32,0.01,0.02,0.03,0.9961947,0,-0.0871557,0,,,,,,
"""


def test_csv_provider(tmp_path):
    p = tmp_path / "telemetry.csv"
    p.write_text(CSV)
    s = fa.telemetry_from_csv(p)
    assert len(s) == 3
    a0, p0 = s[0]
    assert (a0.timestamp, a0.roll, a0.yaw, a0.gimbal_q, a0.gimbal_frame) == (
        0.0,
        0.1,
        0.3,
        (1.0, 0, 0, 0),
        "body",
    )
    assert p0.lat_deg == 47.1 and p0.vd == -0.5 and p0.alt_m == 500.0
    assert s[1][0].gimbal_q is None and s[2][1] is None


def test_csv_provider_errors_name_file_and_line(tmp_path):
    p = tmp_path / "bad.csv"
    p.write_text("t,roll,pitch\n0,0,0\n")
    with pytest.raises(fa.TelemetryError, match=r"bad\.csv: telemetry CSV lacks column\(s\) yaw"):
        fa.telemetry_from_csv(p)
    p.write_text("t,roll,pitch,yaw\n0,0,0,0\n0.02,x,0,0\n")
    with pytest.raises(fa.TelemetryError, match=r"bad\.csv: skipped 1 unparseable .*line 3"):
        fa.telemetry_from_csv(p)
    with pytest.raises(fa.TelemetryError, match="not found"):
        fa.telemetry_from_csv(tmp_path / "nope.csv")


def test_tlog_provider_reads_vehicle_traffic_only(sitl_samples):
    # README: b_yaw_sweep holds 2059 ATTITUDE from system 1 component 1 over 41 s
    assert len(sitl_samples) == 2059
    assert sitl_samples[0][0].timestamp == 0.0 and 40 < sitl_samples[-1][0].timestamp < 42
    assert sum(a.gimbal_q is not None for a, _ in sitl_samples) > 2000
    yaw_rate = max(abs(a.yawspeed) for a, _ in sitl_samples)
    assert 0.35 < yaw_rate < 0.45  # 20 deg/s sweep, peaks 23 deg/s


def test_answers_request_message_and_timesync_and_streams_from_csv(tmp_path):
    p = tmp_path / "telemetry.csv"
    p.write_text(CSV)
    port = free_udp_port()
    gcs = connect(f"udpin:127.0.0.1:{port}", 1, 191)
    fake = fa.FakeAutopilot(
        f"udpout:127.0.0.1:{port}", fa.telemetry_from_csv(p), loop=False, timesync_request_interval_s=0.2
    ).start()
    try:
        hb = gcs.recv_match(type="HEARTBEAT", blocking=True, timeout=3)
        assert (
            hb is not None
            and hb.type == M.MAV_TYPE_QUADROTOR
            and hb.autopilot == M.MAV_AUTOPILOT_ARDUPILOTMEGA
        )
        assert (hb.get_srcSystem(), hb.get_srcComponent()) == (1, 1)
        gcs.mav.command_long_send(
            1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, M.MAVLINK_MSG_ID_SYSTEM_TIME, 0, 0, 0, 0, 0, 0
        )
        ack = gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=3)
        assert ack.command == M.MAV_CMD_REQUEST_MESSAGE and ack.result == M.MAV_RESULT_ACCEPTED
        gcs.mav.command_long_send(1, 1, M.MAV_CMD_REQUEST_MESSAGE, 0, 99999, 0, 0, 0, 0, 0, 0)
        ack = gcs.recv_match(type="COMMAND_ACK", blocking=True, timeout=3)
        assert ack.result == M.MAV_RESULT_UNSUPPORTED
        t0 = time.monotonic_ns()
        gcs.mav.timesync_send(0, t0)
        ts = gcs.recv_match(type="TIMESYNC", condition="TIMESYNC.tc1 != 0", blocking=True, timeout=3)
        assert ts.ts1 == t0 and 0 < ts.tc1 < 5e9  # its boot time, ns, started with it
        req = gcs.recv_match(type="TIMESYNC", condition="TIMESYNC.tc1 == 0", blocking=True, timeout=3)
        assert req is not None  # it asks for our time too (ArduPilot does every 10 s)
        att = gcs.recv_match(
            type="ATTITUDE", condition="ATTITUDE.time_boot_ms > 200", blocking=True, timeout=3
        )
        assert att.roll == pytest.approx(0.12)  # not looping: the last CSV row is held
        gim = gcs.recv_match(type="GIMBAL_DEVICE_ATTITUDE_STATUS", blocking=True, timeout=3)
        assert gim.flags == 44 and gim.gimbal_device_id == 1
    finally:
        fake.stop()
        gcs.close()


def test_cli_arguments_and_bad_input(tmp_path):
    parser = argparse.ArgumentParser()
    fa.add_arguments(parser)
    args = parser.parse_args(["--csv", str(tmp_path / "missing.csv"), "--duration", "0.1"])
    with pytest.raises(InputError, match="missing.csv: telemetry file not found"):
        fa.run_from_args(args)
    args = parser.parse_args(
        ["--url", f"udpout:127.0.0.1:{free_udp_port()}", "--duration", "0.3", "--rate-hz", "60"]
    )
    assert fa.run_from_args(args) == 0


def test_separate_process_autopilot_feeds_the_bridge(sitl_dir):
    """The fake autopilot as its own process (python -m ...) replaying a SITL tlog."""
    port = free_udp_port()
    att = ListBuffer()
    bridge = MavlinkBridge(MavlinkConfig(url=f"udpin:127.0.0.1:{port}"), att).start()
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "sim_fixtures.fake_autopilot",
            "--url",
            f"udpout:127.0.0.1:{port}",
            "--tlog",
            str(sitl_dir / "a_hover.tlog"),
            "--duration",
            "6",
        ],
        stdout=subprocess.PIPE,
        stderr=subprocess.STDOUT,
        text=True,
    )
    try:
        assert bridge.wait_link(10.0)
        assert wait_for(lambda: len(att.snapshot()) > 20, 5.0)
        a = att.snapshot()[-1]
        assert abs(a.timestamp - time.monotonic()) < 0.2 and a.gimbal_q is not None
        assert bridge.status()["timesync"]["source"] == "timesync"
    finally:
        proc.terminate()
        out = proc.communicate(timeout=5)[0]
        bridge.stop()
    assert "fake autopilot: system 1 on udpout:127.0.0.1" in out


def test_eyeinsky_sim_autopilot_replays_a_scenario(capsys):
    from app.cli import main

    port = free_udp_port()
    gcs = connect(f"udpin:127.0.0.1:{port}", 1, 191)
    try:
        assert main(["sim", "autopilot", "--scenario", "nope", "--duration", "0.1"]) == 1
        assert "unknown scenario" in capsys.readouterr().err
        assert (
            main(
                [
                    "sim",
                    "autopilot",
                    "--scenario",
                    "M2",
                    "--url",
                    f"udpout:127.0.0.1:{port}",
                    "--duration",
                    "0.5",
                ]
            )
            == 0
        )
        out = capsys.readouterr().out
        assert "fake autopilot: system 1" in out and "(32.0 s)" in out
        att = gcs.recv_match(type="ATTITUDE", blocking=True, timeout=1)
        first = fa.telemetry_from_scenario("M2")[0][0]
        assert att is not None and att.yaw == pytest.approx(first.yaw, abs=0.05)  # starts at t = 0
    finally:
        gcs.close()
