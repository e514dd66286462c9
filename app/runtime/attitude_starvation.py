"""Notice when the MAVLink link is "up" but attitude does not reach the frames.

A UDP flood can keep the heartbeat alive while most ATTITUDE messages are lost or late: the link
looks up, yet frames run on optical flow alone. The loop's telemetry callback notes, per frame,
whether the link was up and whether attitude was there; the run summary gets a warning when most
link-up frames went without it.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field


@dataclass
class StarvationMeter:
    """Counts link-up frames with and without attitude; :meth:`warning` judges the run."""

    link_up: Callable[[], bool]
    min_frames: int = 30
    max_missing_share: float = 0.5
    frames_link_up: int = 0
    frames_starved: int = 0
    details: Callable[[], str] = field(default=lambda: "")
    rate_hz: Callable[[], float] | None = None
    requested_hz: float = 0.0
    min_rate_share: float = 0.5
    _rates: list[float] = field(default_factory=list)

    def note(self, has_attitude: bool) -> None:
        """One frame's telemetry lookup."""
        if self.link_up():
            self.frames_link_up += 1
            self.frames_starved += not has_attitude
            if self.rate_hz is not None and self.frames_link_up % 10 == 0 and len(self._rates) < 100_000:
                self._rates.append(float(self.rate_hz()))

    def warning(self) -> str | None:
        """The summary warning when attitude was missing on most link-up frames, else None."""
        n, k = self.frames_link_up, self.frames_starved
        if n < self.min_frames:
            return None
        extra = self.details()
        extra = f": {extra}" if extra else ""
        if k > self.max_missing_share * n:
            return (
                f"attitude starved: the autopilot was heard for {n} frames but {k} of them "
                f"({100 * k / n:.0f} %) had no attitude (IMU cue lost; a flood or a lossy link?){extra}"
            )
        rates = sorted(self._rates)
        median = rates[len(rates) // 2] if rates else 0.0
        if (
            rates
            and self.requested_hz > 0
            and rates[len(rates) // 2] < self.min_rate_share * self.requested_hz
        ):
            return (
                f"attitude starved: ATTITUDE reached the pipeline at {median:.1f} Hz (median) "
                f"of the {self.requested_hz:.0f} Hz requested while the autopilot was heard (a flood or a "
                f"lossy link?){extra}"
            )
        return None
