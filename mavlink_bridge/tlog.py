"""Read a MAVLink telemetry log (``.tlog``) into pipeline types: the vehicle's attitude, gimbal and
position as the autopilot sent them (``eyeinsky run --telemetry FLIGHT.tlog``, the fake autopilot's
replays and the simulator's SITL-log scenarios all read logs through here)."""

from __future__ import annotations

import math
from pathlib import Path

from mavlink_bridge.mav import mavutil
from perception.types import Attitude, VehiclePosition

Sample = tuple[Attitude, VehiclePosition | None]


class TlogError(ValueError):
    """A log could not be read (the message names the file and the problem)."""


def read_tlog(path: str | Path, system_id: int = 1, component_id: int = 1) -> list[Sample]:
    """ATTITUDE samples of a MAVLink ``.tlog``, each with the newest gimbal quaternion (body-relative,
    as ArduPilot's servo mount reports it) and position before it; t from the first ATTITUDE.

    Args:
        path: the log.
        system_id: the vehicle's system id (the log also holds the recording side's own traffic).
        component_id: the autopilot's component id.

    Raises:
        TlogError: the file is missing or holds no ATTITUDE of that system and component.
    """
    p = Path(path)
    if not p.is_file():
        raise TlogError(f"{p}: tlog not found")
    log_conn = mavutil.mavlink_connection(str(p))
    out: list[Sample] = []
    gq: tuple[float, float, float, float] | None = None
    pos_raw = None
    t0: float | None = None
    try:
        while True:
            msg = log_conn.recv_match(
                type=["ATTITUDE", "GIMBAL_DEVICE_ATTITUDE_STATUS", "GLOBAL_POSITION_INT"]
            )
            if msg is None:
                break
            if msg.get_srcSystem() != system_id or msg.get_srcComponent() != component_id:
                continue
            mt = msg.get_type()
            if mt == "GIMBAL_DEVICE_ATTITUDE_STATUS":
                q = tuple(float(v) for v in msg.q)
                if all(math.isfinite(v) for v in q):
                    gq = q  # type: ignore[assignment]
            elif mt == "GLOBAL_POSITION_INT":
                pos_raw = msg
            else:
                tb = msg.time_boot_ms / 1000.0
                t0 = tb if t0 is None else t0
                t = tb - t0
                att = Attitude(
                    t,
                    msg.roll,
                    msg.pitch,
                    msg.yaw,
                    msg.rollspeed,
                    msg.pitchspeed,
                    msg.yawspeed,
                    gimbal_q=gq,
                    gimbal_frame="body",
                )
                pos = None
                if pos_raw is not None and (pos_raw.lat or pos_raw.lon):
                    pos = VehiclePosition(
                        t,
                        pos_raw.lat * 1e-7,
                        pos_raw.lon * 1e-7,
                        pos_raw.alt / 1000.0,
                        pos_raw.relative_alt / 1000.0,
                        pos_raw.vx / 100.0,
                        pos_raw.vy / 100.0,
                        pos_raw.vz / 100.0,
                    )
                out.append((att, pos))
    finally:
        log_conn.close()
    if not out:
        raise TlogError(f"{p}: no ATTITUDE from system {system_id} component {component_id}")
    return out
