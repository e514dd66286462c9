"""Watch the rate each requested stream really arrives at, and ask again when it falls.

An accepted SET_MESSAGE_INTERVAL is no promise: on ArduPilot a REQUEST_DATA_STREAM from a GCS on
the same link (MAVProxy sends one every 15 s) silently resets the whole stream group, e.g.
ATTITUDE from 50 to 4 Hz. :class:`RateWatch` measures each stream's received rate over a sliding
window; a stream below ``low_fraction`` of its request for longer than ``low_for_s`` is due for a
new request, at most once per ``min_interval_s`` (doubling, up to ``max_interval_s``, while it does
not recover), and is reported once.
"""

from __future__ import annotations

import collections
from dataclasses import dataclass, field


@dataclass
class StreamRate:
    """What is known about one watched stream."""

    name: str
    requested_hz: float
    arrivals: collections.deque = field(default_factory=lambda: collections.deque(maxlen=4096))
    received: int = 0  # all arrivals since the last reset
    watch_from: float | None = None  # when its request was accepted (None: not watched)
    low_since: float | None = None
    last_request: float = float("-inf")
    backoff_s: float = 0.0
    rerequests: int = 0
    warned: bool = False


class RateWatch:
    """Received rates of the requested streams and when to re-request them. The bridge thread owns
    it; :meth:`status` may be called from another thread (it only reads copies)."""

    def __init__(
        self,
        window_s: float = 1.0,
        low_fraction: float = 0.5,
        low_for_s: float = 2.0,
        min_interval_s: float = 5.0,
        max_interval_s: float = 60.0,
    ) -> None:
        self.window_s = window_s
        self.low_fraction = low_fraction
        self.low_for_s = low_for_s
        self.min_interval_s = min_interval_s
        self.max_interval_s = max_interval_s
        self.streams: dict[int, StreamRate] = {}

    def reset(self, requested: dict[int, tuple[str, float]]) -> None:
        """Start over with ``{msg_id: (name, rate_hz)}`` (a new link or a rebooted autopilot)."""
        self.streams = {mid: StreamRate(name, hz) for mid, (name, hz) in requested.items()}

    def on_message(self, msg_id: int, now: float) -> None:
        """Count one arrival of ``msg_id``."""
        s = self.streams.get(msg_id)
        if s is not None:
            s.received += 1
            arr = s.arrivals
            arr.append(now)
            while arr[0] < now - 2.0 * self.window_s:  # keep about one window: counting stays cheap
                arr.popleft()

    def accepted(self, msg_id: int, now: float) -> None:
        """The autopilot ACKed the request: judge the stream from now on."""
        s = self.streams.get(msg_id)
        if s is not None:
            s.watch_from = now
            s.low_since = None
            s.last_request = now

    def received_hz(self, msg_id: int, now: float) -> float | None:
        """Arrivals per second over the last window (None until there is half a window to judge)."""
        s = self.streams.get(msg_id)
        if s is None:
            return None
        start = now - self.window_s
        if s.watch_from is not None:
            start = max(start, s.watch_from)
        span = now - start
        if span < 0.5 * self.window_s:
            return None
        n = sum(1 for t in list(s.arrivals) if start < t <= now)  # list(): one atomic copy
        return n / span

    def due(self, now: float) -> list[tuple[int, str]]:
        """Streams to request again now, each with a one-time warning text ('' after the first)."""
        out: list[tuple[int, str]] = []
        for mid, s in list(self.streams.items()):
            if s.watch_from is None:
                continue
            hz = self.received_hz(mid, now)
            if hz is None:
                continue
            if hz >= self.low_fraction * s.requested_hz:
                s.low_since, s.backoff_s = None, 0.0
                continue
            if s.low_since is None:
                s.low_since = now
            if now - s.low_since <= self.low_for_s:
                continue
            wait = max(self.min_interval_s, s.backoff_s)
            if now - s.last_request < wait:
                continue
            s.last_request = now
            s.backoff_s = min(self.max_interval_s, 2.0 * wait) if s.rerequests else self.min_interval_s
            s.rerequests += 1
            text = ""
            if not s.warned:
                s.warned = True
                if not s.received:
                    text = (
                        f"{s.name} was accepted at {s.requested_hz:g} Hz but never arrives (nothing to "
                        "send it, e.g. no gimbal on this vehicle?); asking again now and then"
                    )
                else:
                    text = (
                        f"{s.name} arrives at {hz:.1f} Hz, {s.requested_hz:g} Hz was asked and accepted "
                        "(a GCS's REQUEST_DATA_STREAM on this link resets it); asking again"
                    )
            out.append((mid, text))
        return out

    def status(self, now: float) -> dict[str, dict]:
        """``{name: {requested_hz, received_hz, rerequests}}`` for the status topic and summary."""
        out = {}
        for mid, s in list(self.streams.items()):
            hz = self.received_hz(mid, now)
            out[s.name] = {
                "requested_hz": s.requested_hz,
                "received_hz": None if hz is None else round(hz, 2),
                "rerequests": s.rerequests,
            }
        return out
