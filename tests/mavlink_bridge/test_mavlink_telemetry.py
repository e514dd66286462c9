"""Decoding autopilot telemetry, checked on real ArduPilot SITL logs."""

from __future__ import annotations

import math

import numpy as np
import pytest

from mavlink_bridge.mav import mavlink2 as M
from mavlink_bridge.mav import mavutil
from mavlink_bridge.telemetry import TelemetryDecoder, gimbal_frame_from_flags
from perception.geometry.rotations import R_GIMBAL_FROM_CAM, camera_rotation


def test_gimbal_frame_from_flags():
    assert gimbal_frame_from_flags(44) == "earth_yaw_vehicle"  # what ArduPilot claims
    assert gimbal_frame_from_flags(M.GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME | 12) == "earth"
    assert gimbal_frame_from_flags(M.GIMBAL_DEVICE_FLAGS_YAW_LOCK) == "earth"  # legacy device
    assert gimbal_frame_from_flags(0) == "earth_yaw_vehicle"


def _decode_log(path, mode):
    dec = TelemetryDecoder(lambda boot_s: boot_s, gimbal_frame=mode)
    conn = mavutil.mavlink_connection(str(path))
    atts, pos = [], []
    try:
        while (
            m := conn.recv_match(type=["ATTITUDE", "GIMBAL_DEVICE_ATTITUDE_STATUS", "GLOBAL_POSITION_INT"])
        ) is not None:
            if (m.get_srcSystem(), m.get_srcComponent()) != (1, 1):
                continue
            t = m.get_type()
            if t == "ATTITUDE":
                a = dec.on_attitude(m)
                if a is not None:
                    atts.append(a)
            elif t == "GIMBAL_DEVICE_ATTITUDE_STATUS":
                dec.on_gimbal(m)
            else:
                p = dec.on_position(m)
                if p is not None:
                    pos.append(p)
    finally:
        conn.close()
    return atts, pos


def _optical_axis_pitch_deg(att) -> float:
    axis = camera_rotation(att) @ np.array([0.0, 0.0, 1.0])  # camera z in NED
    return math.degrees(-math.asin(axis[2]))


def test_sitl_servo_gimbal_is_body_relative(sitl_dir):
    """c_square_land: the vehicle pitches to -30 deg while the gimbal holds -20 deg (after its command).

    Composing the quaternion with the body attitude ("body") gives a steady camera pitch; taking
    the flags at their word (roll/pitch earth-locked) makes the camera pitch swing with the vehicle.
    """
    body, _ = _decode_log(sitl_dir / "c_square_land.tlog", "body")
    flags, _ = _decode_log(sitl_dir / "c_square_land.tlog", "flags")
    assert len(body) > 3000 and all(a.gimbal_frame == "body" for a in body if a.gimbal_q is not None)
    assert {a.gimbal_frame for a in flags if a.gimbal_q is not None} == {"earth_yaw_vehicle"}
    veh_pitch = np.degrees([a.pitch for a in body])
    assert veh_pitch.min() < -25  # the manoeuvre is really there
    pb = np.array([_optical_axis_pitch_deg(a) for a in body if a.gimbal_q is not None])
    pf = np.array([_optical_axis_pitch_deg(a) for a in flags if a.gimbal_q is not None])
    assert pb.std() < 0.4 * pf.std()
    late = pb[len(pb) // 3 :]  # after the -20 deg command
    assert abs(np.median(late) - (-20.0)) < 3.0


def test_sitl_hover_camera_at_default_minus_35(sitl_dir):
    atts, pos = _decode_log(sitl_dir / "a_hover.tlog", "body")
    p = np.array([_optical_axis_pitch_deg(a) for a in atts if a.gimbal_q is not None])
    assert len(p) > 2000 and np.all(np.abs(p + 35.0) < 0.5)
    assert pos and -36 < pos[-1].lat_deg < -35 and 149 < pos[-1].lon_deg < 150  # CMAC, Canberra
    assert 25 < pos[-1].relative_alt_m < 35  # hovering at 30 m


def test_camera_rotation_composition_matches_gimbal_matrix():
    dec = TelemetryDecoder(lambda s: s, "body")
    q = (math.cos(math.radians(-35) / 2), 0.0, math.sin(math.radians(-35) / 2), 0.0)  # pitch -35 deg
    g = M.MAVLink_gimbal_device_attitude_status_message(0, 0, 1000, 44, list(q), 0, 0, 0, 0, 0, 0, 1)
    assert dec.on_gimbal(g)
    a = dec.on_attitude(M.MAVLink_attitude_message(1010, 0.0, 0.0, math.radians(90), 0, 0, 0))
    R = camera_rotation(a) @ R_GIMBAL_FROM_CAM.T  # R_ned_from_gimbal
    fwd = R @ np.array([1.0, 0.0, 0.0])
    assert fwd == pytest.approx([0.0, math.cos(math.radians(35)), math.sin(math.radians(35))], abs=1e-6)


def test_unusable_messages_are_rejected():
    dec = TelemetryDecoder(lambda s: s + 100.0, "body")
    nan = float("nan")
    assert not dec.on_gimbal(
        M.MAVLink_gimbal_device_attitude_status_message(0, 0, 1, 44, [nan] * 4, 0, 0, 0, 0, 0, 0, 1)
    )
    assert not dec.on_gimbal(
        M.MAVLink_gimbal_device_attitude_status_message(0, 0, 1, 44, [0, 0, 0, 0], 0, 0, 0, 0, 0, 0, 1)
    )
    assert dec.on_attitude(M.MAVLink_attitude_message(5, nan, 0, 0, 0, 0, 0)) is None
    a = dec.on_attitude(M.MAVLink_attitude_message(5000, 0.1, 0.2, 0.3, nan, 0, 0))
    assert a.timestamp == pytest.approx(105.0) and a.rollspeed == 0.0 and a.gimbal_q is None
    assert (
        dec.on_position(M.MAVLink_global_position_int_message(5000, 0, 0, 0, 0, 0, 0, 0, 0)) is None
    )  # no fix
    unmapped = TelemetryDecoder(lambda s: None)
    assert unmapped.on_attitude(M.MAVLink_attitude_message(5, 0, 0, 0, 0, 0, 0)) is None
