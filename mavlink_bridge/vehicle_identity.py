"""Which system on the link is our vehicle's autopilot.

With ``system_id`` unset, the first heartbeat used to decide, so a stranger's heartbeat that arrived
before the autopilot's took the vehicle id and the real autopilot was ignored as foreign for the
whole run. Now a sysid is adopted only from heartbeats whose type and autopilot fields say
"vehicle autopilot", and only once it has sent ``adopt_heartbeats`` of them within
``adopt_window_s`` (ArduPilot and PX4 send 1 Hz); the first system that does wins and the choice
is kept. Another autopilot heard later is warned about once per sysid and counted, never adopted.
A configured ``system_id`` is the only one ever accepted.
"""

from __future__ import annotations

import collections
import logging
from dataclasses import dataclass, field

from mavlink_bridge.mav import mavlink2 as M

log = logging.getLogger(__name__)

# MAV_TYPEs that are not a vehicle's autopilot even when their autopilot field is set.
NON_VEHICLE_TYPES = frozenset(
    {
        M.MAV_TYPE_GCS,
        M.MAV_TYPE_ONBOARD_CONTROLLER,
        M.MAV_TYPE_CAMERA,
        M.MAV_TYPE_GIMBAL,
        M.MAV_TYPE_ADSB,
        M.MAV_TYPE_ANTENNA_TRACKER,
        M.MAV_TYPE_SERVO,
        M.MAV_TYPE_ODID,
        M.MAV_TYPE_BATTERY,
        M.MAV_TYPE_LOG,
        M.MAV_TYPE_OSD,
        M.MAV_TYPE_IMU,
        M.MAV_TYPE_GPS,
        M.MAV_TYPE_WINCH,
        M.MAV_TYPE_GENERIC,
    }
)
_MAX_CANDIDATES = 64  # a flood of made-up sysids must not grow memory


def is_autopilot_heartbeat(mav_type: int, autopilot: int) -> bool:
    """True when a HEARTBEAT's fields say it comes from a vehicle's flight controller."""
    return autopilot != M.MAV_AUTOPILOT_INVALID and mav_type not in NON_VEHICLE_TYPES


@dataclass
class VehicleIdentity:
    """Adopts and then holds the vehicle's system id (see the module docstring)."""

    configured: int | None = None
    adopt_heartbeats: int = 3
    adopt_window_s: float = 3.5
    system_id: int | None = None
    others_warned: set[int] = field(default_factory=set)
    other_autopilot_heartbeats: int = 0
    _seen: collections.OrderedDict[int, collections.deque[float]] = field(
        default_factory=collections.OrderedDict
    )

    def __post_init__(self) -> None:
        if self.configured is not None:
            self.system_id = self.configured

    def on_heartbeat(self, src: int, mav_type: int, autopilot: int, now: float) -> str:
        """Classify one heartbeat: ``"vehicle"``, ``"adopted"`` (just became the vehicle),
        ``"candidate"`` (an autopilot not yet persistent), ``"other"`` (another autopilot), ``"ignored"``."""
        if not is_autopilot_heartbeat(mav_type, autopilot):
            return "ignored"
        if self.system_id is not None:
            if src == self.system_id:
                return "vehicle"
            self.other_autopilot_heartbeats += 1
            if src not in self.others_warned and len(self.others_warned) < _MAX_CANDIDATES:
                self.others_warned.add(src)
                log.warning(
                    "MAVLink: another autopilot heartbeat from system %d; staying with system %d%s",
                    src,
                    self.system_id,
                    " (configured)" if self.configured is not None else "",
                )
            return "other"
        times = self._seen.get(src)
        if times is None:
            times = self._seen[src] = collections.deque(maxlen=self.adopt_heartbeats)
            while len(self._seen) > _MAX_CANDIDATES:
                self._seen.popitem(last=False)
        times.append(now)
        if len(times) >= self.adopt_heartbeats and now - times[0] <= self.adopt_window_s:
            self.system_id = src
            self._seen.clear()
            log.info(
                "MAVLink: vehicle system id %d adopted (%d autopilot heartbeats within %.1f s)",
                src,
                self.adopt_heartbeats,
                self.adopt_window_s,
            )
            return "adopted"
        return "candidate"
