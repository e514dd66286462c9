"""Recent vehicle positions, queried by time (what the MAVLink bridge and telemetry replay push into)."""

from __future__ import annotations

import bisect
import math
import threading

from perception.types import VehiclePosition


class PositionBuffer:
    """Thread-safe, bounded, time-ordered positions; ``at(t)`` is the latest sample at or before ``t``.

    Positions change slowly next to attitude and arrive at a few Hz, so the latest sample (not an
    interpolation) is what geolocation uses; a sample older than ``max_age_s`` is no answer.
    Non-finite and out-of-order samples are dropped.
    """

    def __init__(self, max_samples: int = 256) -> None:
        self._t: list[float] = []
        self._p: list[VehiclePosition] = []
        self._max = max_samples
        self._lock = threading.Lock()

    def push(self, pos: VehiclePosition) -> bool:
        """Add a sample; False when it was rejected (non-finite, or not newer than the last one)."""
        if not all(math.isfinite(v) for v in (pos.timestamp, pos.lat_deg, pos.lon_deg, pos.alt_m)):
            return False
        with self._lock:
            if self._t and pos.timestamp <= self._t[-1]:
                return False
            self._t.append(pos.timestamp)
            self._p.append(pos)
            if len(self._t) > 2 * self._max:
                del self._t[: -self._max]
                del self._p[: -self._max]
        return True

    def at(self, t: float, max_age_s: float = 1.0) -> VehiclePosition | None:
        """Latest position at or before ``t`` if it is at most ``max_age_s`` old."""
        with self._lock:
            i = bisect.bisect_right(self._t, t) - 1
            if i < 0 or t - self._t[i] > max_age_s:
                return None
            return self._p[i]
