"""Just enough of a flight controller for the fake autopilot to answer a pilot: flight mode,
take-off and yaw commands move the replayed telemetry (an altitude and a heading offset ramped at
Copter-like rates), so a GCS can "fly" the fake and a flown simulated camera turns with it."""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from mavlink_bridge.mav import mavlink2 as M
from perception.types import Attitude, VehiclePosition

GUIDED = 4  # Copter custom mode
CLIMB_M_S = 2.5  # WPNAV_SPEED_UP
YAW_RATE_DEG_S = 30.0  # a CONDITION_YAW without a rate


def _ramp(start: float, target: float, rate: float, t0: float, now: float) -> float:
    step = rate * max(0.0, now - t0)
    return target if abs(target - start) <= step else start + math.copysign(step, target - start)


@dataclass
class FlightState:
    """Mode, and the altitude / heading the pilot commanded on top of the replay."""

    mode: int = GUIDED
    _alt: tuple[float, float, float] = (0.0, 0.0, 0.0)  # (start, target, t0) metres
    _yaw: tuple[float, float, float, float] = (0.0, 0.0, 0.0, math.radians(YAW_RATE_DEG_S))

    def alt_offset(self, now: float) -> float:
        s, tgt, t0 = self._alt
        return _ramp(s, tgt, CLIMB_M_S, t0, now)

    def yaw_offset(self, now: float) -> float:
        s, tgt, t0, rate = self._yaw
        return _ramp(s, tgt, rate, t0, now)

    def command(self, cmd: int, p: tuple[float, ...], armed: bool, now: float) -> int | None:
        """MAV_RESULT for a flight command, or None when ``cmd`` is not one."""
        if cmd == M.MAV_CMD_DO_SET_MODE:
            self.mode = int(p[1])
            return M.MAV_RESULT_ACCEPTED
        if cmd == M.MAV_CMD_NAV_TAKEOFF:
            if not armed or self.mode != GUIDED:
                return M.MAV_RESULT_FAILED
            self._alt = (self.alt_offset(now), float(p[6]), now)
            return M.MAV_RESULT_ACCEPTED
        if cmd == M.MAV_CMD_CONDITION_YAW:
            angle, rate, direction, relative = math.radians(p[0]), p[1], p[2], p[3]
            cur = self.yaw_offset(now)
            # Absolute angles are taken relative to the replay's heading (the fake has no own yaw).
            target = cur + (angle if direction >= 0 else -angle) if relative else angle
            self._yaw = (cur, target, now, math.radians(rate if rate > 0 else YAW_RATE_DEG_S))
            return M.MAV_RESULT_ACCEPTED
        return None

    def apply(self, att: Attitude, pos: VehiclePosition | None, now: float):
        """The replayed sample with the commanded offsets."""
        dyaw, dalt = self.yaw_offset(now), self.alt_offset(now)
        if dyaw:
            yaw = (att.yaw + dyaw + math.pi) % (2 * math.pi) - math.pi
            att = dataclasses.replace(att, yaw=yaw)
        if dalt and pos is not None:
            pos = dataclasses.replace(pos, alt_m=pos.alt_m + dalt, relative_alt_m=pos.relative_alt_m + dalt)
        return att, pos
