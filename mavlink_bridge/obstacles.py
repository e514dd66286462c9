"""OBSTACLE_DISTANCE_3D as ArduPilot's proximity backend (``AP_Proximity_MAV``) reads it.

- One ``time_boot_ms`` per frame: a message with a new stamp starts a new set of obstacles, so
  two targets of one frame stamped a millisecond apart would erase each other.
- Only obstacles within ``[min, max]`` go out (the others are counted); ``max`` itself stays
  ≤ 655 m, which ArduPilot's DISTANCE_SENSOR output can hold in uint16 centimetres.
- Without an obstacle for ``clear_interval_s`` an empty message (zero vector, new stamp) goes out:
  ArduPilot counts it as data and clears the old obstacles. With ``PRX1_TYPE`` = 2 this is what lets
  the vehicle arm before the first target ("PRX1: No Data"), and it keeps the sensor from timing
  out (500 ms) between targets.
"""

from __future__ import annotations

import collections
import math
from collections.abc import Iterable

from mavlink_bridge.mav import mavlink2 as M
from mavlink_bridge.targets import TargetInfo, obstacle_in_range, obstacle_xyz_frd


class ObstacleOutput:
    """Builds the OBSTACLE_DISTANCE_3D messages of each frame and the keep-alive between them."""

    def __init__(self, min_m: float, max_m: float, clear_interval_s: float = 0.2) -> None:
        self.min_m, self.max_m = float(min_m), float(max_m)
        self.clear_interval_s = clear_interval_s
        self.counters: collections.Counter[str] = collections.Counter()
        self._last_sent = -math.inf
        self._last_stamp: int | None = None

    def _stamp(self, uptime_ms: int) -> int:
        # Strictly new per batch, even two batches in the same millisecond.
        stamp = uptime_ms if self._last_stamp is None or uptime_ms != self._last_stamp else uptime_ms + 1
        self._last_stamp = stamp & 0xFFFFFFFF
        return self._last_stamp

    def _message(self, stamp: int, obstacle_id: int, xyz: tuple[float, float, float]):
        return M.MAVLink_obstacle_distance_3d_message(
            stamp,
            M.MAV_DISTANCE_SENSOR_UNKNOWN,
            M.MAV_FRAME_BODY_FRD,
            obstacle_id,
            *xyz,
            self.min_m,
            self.max_m,
        )

    def frame(self, targets: Iterable[TargetInfo], uptime_ms: int, now: float) -> list:
        """The messages for one frame's confirmed targets (all with one stamp)."""
        xyzs = []
        for t in targets:
            xyz = obstacle_xyz_frd(t)
            if xyz is None or not all(math.isfinite(v) for v in xyz):
                continue
            if not obstacle_in_range(xyz, self.min_m, self.max_m):
                r = math.sqrt(sum(v * v for v in xyz))
                self.counters["obstacles_beyond_max" if r > self.max_m else "obstacles_below_min"] += 1
                continue
            xyzs.append((t.track_id & 0xFFFF, xyz))
        if not xyzs:
            return []
        stamp = self._stamp(uptime_ms)
        self._last_sent = now
        self.counters["obstacles_sent"] += len(xyzs)
        return [self._message(stamp, oid, xyz) for oid, xyz in xyzs]

    def keepalive(self, uptime_ms: int, now: float):
        """An empty OBSTACLE_DISTANCE_3D when none went out for ``clear_interval_s``, else None."""
        if self.clear_interval_s <= 0 or now - self._last_sent < self.clear_interval_s:
            return None
        self._last_sent = now
        self.counters["obstacle_clears"] += 1
        return self._message(self._stamp(uptime_ms), 0, (0.0, 0.0, 0.0))
