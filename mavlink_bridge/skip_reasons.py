"""Why a target was not sent on an output, counted by reason (for the bridge status and the run summary)."""

from __future__ import annotations

import threading
from collections import Counter

# Reasons a geolocated target is withheld from ADSB_VEHICLE. Other gates add their own names.
NO_GEOLOCATION = "no_geolocation"
GEO_NOT_FINITE = "geo_not_finite"
RANGE_UNKNOWN = "range_unknown"
RANGE_IMPLAUSIBLE = "range_implausible"
RANGE_TOO_UNCERTAIN = "range_too_uncertain"  # sigma wider than mavlink.adsb_max_range_sigma_rel


class SkipCounter:
    """A thread-safe count per reason; ``as_dict`` is JSON-able and lists only reasons that occurred."""

    def __init__(self) -> None:
        self._c: Counter[str] = Counter()
        self._lock = threading.Lock()

    def count(self, reason: str, n: int = 1) -> None:
        """Add ``n`` skips for ``reason``."""
        with self._lock:
            self._c[reason] += n

    def __getitem__(self, reason: str) -> int:
        with self._lock:
            return self._c[reason]

    def total(self) -> int:
        """All skips, whatever the reason."""
        with self._lock:
            return sum(self._c.values())

    def as_dict(self) -> dict[str, int]:
        """``{reason: count}``, sorted by reason."""
        with self._lock:
            return dict(sorted(self._c.items()))
