"""Decode ATTITUDE / GIMBAL_DEVICE_ATTITUDE_STATUS / GLOBAL_POSITION_INT into pipeline types."""

from __future__ import annotations

import math
from typing import Literal

from mavlink_bridge.mav import mavlink2
from perception.types import Attitude, VehiclePosition

GimbalFrame = Literal["body", "earth", "earth_yaw_vehicle"]


def gimbal_frame_from_flags(flags: int) -> GimbalFrame:
    """The quaternion frame GIMBAL_DEVICE_ATTITUDE_STATUS claims (MAVLink gimbal protocol v2).

    Roll and pitch are earth-referenced in both flagged cases; the two yaw flags say whether yaw is
    relative to the vehicle heading or absolute. Old devices set neither: YAW_LOCK then means an
    earth-referenced yaw, otherwise yaw follows the vehicle.
    """
    if flags & mavlink2.GIMBAL_DEVICE_FLAGS_YAW_IN_EARTH_FRAME:
        return "earth"
    if flags & mavlink2.GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME:
        return "earth_yaw_vehicle"
    return "earth" if flags & mavlink2.GIMBAL_DEVICE_FLAGS_YAW_LOCK else "earth_yaw_vehicle"


class TelemetryDecoder:
    """Turn autopilot messages into :class:`Attitude` / :class:`VehiclePosition` in host time.

    ``to_host`` maps autopilot boot seconds to host monotonic seconds (``ClockMapper.to_host``).
    ``gimbal_frame`` is the configured composition ("flags" trusts the message's flags; ArduPilot
    servo mounts report body-relative quaternions whatever their flags say, hence "body").
    """

    def __init__(
        self,
        to_host,
        gimbal_frame: str = "body",
        gimbal_max_age_s: float = 0.5,
        gimbal_device_id: int | None = None,
    ) -> None:
        self._to_host = to_host
        self._mode = gimbal_frame
        self._max_age = gimbal_max_age_s
        self._device_id = gimbal_device_id
        self._gimbal: tuple[float, tuple[float, float, float, float], GimbalFrame] | None = None
        self.gimbal_flags: int | None = None

    def reset(self) -> None:
        """Drop the remembered gimbal sample (reboot / relink)."""
        self._gimbal = None

    def on_gimbal(self, msg) -> bool:
        """Remember the latest gimbal quaternion; False when the message is unusable."""
        dev = int(getattr(msg, "gimbal_device_id", 0) or 0)
        if self._device_id is not None and dev not in (0, self._device_id):
            return False
        q = tuple(float(v) for v in msg.q)
        n = math.sqrt(sum(v * v for v in q)) if all(math.isfinite(v) for v in q) else 0.0
        if len(q) != 4 or not (0.5 < n < 1.5):
            return False
        q = tuple(v / n for v in q)
        flags = int(msg.flags)
        self.gimbal_flags = flags
        frame = gimbal_frame_from_flags(flags) if self._mode == "flags" else self._mode
        self._gimbal = (msg.time_boot_ms / 1000.0, q, frame)  # type: ignore[assignment]
        return True

    def on_attitude(self, msg) -> Attitude | None:
        """Attitude in host time with the latest gimbal sample attached; None when unmappable."""
        boot_s = msg.time_boot_ms / 1000.0
        t = self._to_host(boot_s)
        if t is None:
            return None
        gq, gframe = None, "body"
        if self._gimbal is not None and abs(self._gimbal[0] - boot_s) <= self._max_age:
            gq, gframe = self._gimbal[1], self._gimbal[2]
        att = Attitude(
            timestamp=t,
            roll=float(msg.roll),
            pitch=float(msg.pitch),
            yaw=float(msg.yaw),
            rollspeed=_finite(msg.rollspeed),
            pitchspeed=_finite(msg.pitchspeed),
            yawspeed=_finite(msg.yawspeed),
            gimbal_q=gq,
            gimbal_frame=gframe,
        )
        return att if att.is_finite() else None

    def on_position(self, msg) -> VehiclePosition | None:
        """GLOBAL_POSITION_INT in host time (degE7, mm, cm/s to degrees, metres, m/s)."""
        t = self._to_host(msg.time_boot_ms / 1000.0)
        if t is None or (msg.lat == 0 and msg.lon == 0):
            return None  # no fix yet
        return VehiclePosition(
            timestamp=t,
            lat_deg=msg.lat * 1e-7,
            lon_deg=msg.lon * 1e-7,
            alt_m=msg.alt / 1000.0,
            relative_alt_m=msg.relative_alt / 1000.0,
            vn=msg.vx / 100.0,
            ve=msg.vy / 100.0,
            vd=msg.vz / 100.0,
        )


def _finite(v: float) -> float:
    v = float(v)
    return v if math.isfinite(v) else 0.0
