"""The parts of ArduPilot's vehicle state the companion meets: parameters, the ADS-B list
(``AP_ADSB``), the MAVLink proximity backend (``AP_Proximity_MAV``) and its arming check.

- ADSB_VEHICLE is consumed only with ``ADSB_TYPE`` > 0, kept when within ``ADSB_LIST_RADIUS``
  (10 km) of the vehicle, and re-sent on each link's ADS-B stream (Copter's default rate is 0).
- OBSTACLE_DISTANCE_3D (``PRX1_TYPE`` = 2): any message counts as data for 500 ms (even one that is
  out of its own min/max, which only clears the sectors); an in-range one fills the 45 deg sector it
  points at. The sectors go out as DISTANCE_SENSOR with distances in uint16 centimetres, so a
  ``max_distance`` above 655.35 m wraps (2000 m reads 33.92 m).
- Arming with ``PRX1_TYPE`` = 2 and no proximity data is refused with "PRX1: No Data".
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

from mavlink_bridge.mav import mavlink2 as M

PROXIMITY_TIMEOUT_S = 0.5  # PROXIMITY_MAV_TIMEOUT_MS
ADSB_TIMEOUT_S = 5.0  # VEHICLE_TIMEOUT_MS
DEFAULT_PARAMS: dict[str, float] = {
    "ADSB_TYPE": 0.0,
    "ADSB_LIST_RADIUS": 10000.0,
    "AVD_ENABLE": 0.0,
    "PRX1_TYPE": 0.0,
}
# Take effect only after MAV_CMD_PREFLIGHT_REBOOT_SHUTDOWN, as on the real autopilot.
REBOOT_REQUIRED = {"ADSB_TYPE", "PRX1_TYPE", "AVD_ENABLE"}


def uint16_cm(metres: float) -> int:
    """A distance as ArduPilot packs it into DISTANCE_SENSOR: centimetres in a uint16 (wraps)."""
    return int(metres * 100.0) & 0xFFFF


def _distance_m(lat1: float, lon1: float, lat2: float, lon2: float) -> float:
    dn = math.radians(lat2 - lat1) * 6371000.0
    de = math.radians(lon2 - lon1) * 6371000.0 * math.cos(math.radians(lat1))
    return math.hypot(dn, de)


@dataclass
class VehicleState:
    """Parameters (active and pending a reboot), ADS-B list, proximity sectors, armed flag."""

    params: dict[str, float] = field(default_factory=lambda: dict(DEFAULT_PARAMS))
    pending: dict[str, float] = field(default_factory=dict)
    armed: bool = False
    adsb: dict[int, tuple[float, object]] = field(default_factory=dict)  # ICAO -> (t, message)
    adsb_dropped_far: int = 0
    adsb_ignored: int = 0
    prx_last: float | None = None
    prx_min_m: float = 0.0
    prx_max_m: float = 0.0
    prx_sectors: dict[int, float] = field(default_factory=dict)  # sector 0..7 -> metres
    _prx_stamp: int | None = None

    def set_param(self, name: str, value: float) -> float:
        """PARAM_SET; returns the value a PARAM_VALUE reports (the stored one)."""
        if name in REBOOT_REQUIRED:
            self.pending[name] = value
        else:
            self.params[name] = value
        return value

    def param_value(self, name: str) -> float | None:
        """What PARAM_VALUE says (a value pending a reboot is already the stored one)."""
        return self.pending.get(name, self.params.get(name))

    def reboot(self) -> None:
        """Apply pending parameters and lose all volatile state."""
        self.params.update(self.pending)
        self.pending.clear()
        self.armed = False
        self.adsb.clear()
        self.prx_last, self.prx_sectors, self._prx_stamp = None, {}, None

    # --- ADS-B
    def on_adsb(self, msg, now: float, vehicle_latlon: tuple[float, float] | None) -> bool:
        """Consume an ADSB_VEHICLE; True when it entered the list."""
        if self.params.get("ADSB_TYPE", 0) <= 0:
            self.adsb_ignored += 1
            return False
        if vehicle_latlon is not None:
            d = _distance_m(vehicle_latlon[0], vehicle_latlon[1], msg.lat * 1e-7, msg.lon * 1e-7)
            if d > self.params.get("ADSB_LIST_RADIUS", 10000.0):
                self.adsb_dropped_far += 1
                return False
        self.adsb[int(msg.ICAO_address)] = (now, msg)
        return True

    def adsb_list(self, now: float) -> list:
        """The ADS-B vehicles still fresh (older than 5 s are dropped)."""
        self.adsb = {k: v for k, v in self.adsb.items() if now - v[0] <= ADSB_TIMEOUT_S}
        return [m for _, m in self.adsb.values()]

    # --- proximity
    def on_obstacle_3d(self, msg, now: float) -> None:
        """AP_Proximity_MAV's handling of OBSTACLE_DISTANCE_3D (only with PRX1_TYPE = 2)."""
        if self.params.get("PRX1_TYPE", 0) != 2:
            return
        stale = self.prx_last is None or now - self.prx_last > PROXIMITY_TIMEOUT_S
        if stale or msg.time_boot_ms != self._prx_stamp:
            self.prx_sectors = {}  # a new time stamp starts a new set of obstacles
        self.prx_last, self._prx_stamp = now, int(msg.time_boot_ms)
        self.prx_min_m, self.prx_max_m = float(msg.min_distance), float(msg.max_distance)
        r = math.sqrt(msg.x * msg.x + msg.y * msg.y + msg.z * msg.z)
        if r == 0 or r < self.prx_min_m or r > self.prx_max_m:
            return
        sector = int(round(math.degrees(math.atan2(msg.y, msg.x)) / 45.0)) % 8
        self.prx_sectors[sector] = min(r, self.prx_sectors.get(sector, math.inf))

    def proximity_has_data(self, now: float) -> bool:
        return self.prx_last is not None and now - self.prx_last <= PROXIMITY_TIMEOUT_S

    def distance_sensor_fields(self, now: float, boot_ms: int) -> list[dict]:
        """DISTANCE_SENSOR fields for each proximity sector holding an obstacle (uint16 cm)."""
        if not self.proximity_has_data(now):
            return []
        return [
            dict(
                time_boot_ms=boot_ms,
                min_distance=uint16_cm(self.prx_min_m),
                max_distance=uint16_cm(self.prx_max_m),
                current_distance=uint16_cm(d),
                type=M.MAV_DISTANCE_SENSOR_LASER,
                id=sector,
                orientation=sector,  # MAV_SENSOR_ROTATION_YAW_0 .. _YAW_315
                covariance=0,
            )
            for sector, d in sorted(self.prx_sectors.items())
        ]

    # --- arming
    def arming_refusal(self, now: float) -> str | None:
        """Why arming is refused now (the text after "Arm: "), or None."""
        if self.params.get("PRX1_TYPE", 0) == 2 and not self.proximity_has_data(now):
            return "PRX1: No Data"
        return None
