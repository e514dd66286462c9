"""TIMESYNC on the wire: our requests, their answers, and our answers to the autopilot's requests.

Each request carries our monotonic time in ns as ``ts1``; the autopilot echoes it with its own
clock in ``tc1``, and :class:`~mavlink_bridge.timesync.ClockMapper` turns the pair into an offset
(the mapping itself lives there). A burst of quick requests after a link-up narrows the offset
fast, then the configured pace. A request with ``tc1 == 0`` is the autopilot syncing to us: it
gets our time back.
"""

from __future__ import annotations

import collections
import time
from typing import Any

from mavlink_bridge.link_state import Outbox
from mavlink_bridge.timesync import ClockMapper

_BURST_SAMPLES = 5  # samples taken at the quick pace after a link-up
_BURST_INTERVAL_S = 0.1
_PENDING_S = 5.0  # an answer later than this is forgotten


class TimesyncExchange:
    """Sends TIMESYNC requests as ``component`` and feeds the answers to ``clock``."""

    def __init__(
        self,
        interval_s: float,
        clock: ClockMapper,
        outbox: Outbox,
        component: int,
        counters: collections.Counter[str],
    ) -> None:
        self.interval_s = interval_s
        self.clock = clock
        self.outbox = outbox
        self.component = component
        self.counters = counters
        self.next_due = 0.0  # host monotonic of the next request
        self._pending: dict[int, float] = {}  # ts1 (ns) -> send time (s)

    def restart(self) -> None:
        """Request now (a new link or a rebooted autopilot: the mapping starts over)."""
        self.next_due = 0.0

    def tick(self, now: float) -> None:
        """Send the next request when it is due (the link must be up)."""
        if now < self.next_due:
            return
        burst = self.counters["timesync_samples"] < _BURST_SAMPLES
        self.next_due = now + (min(_BURST_INTERVAL_S, self.interval_s) if burst else self.interval_s)
        ts1 = time.monotonic_ns()
        self._pending = {k: v for k, v in self._pending.items() if now - v < _PENDING_S}
        self._pending[ts1] = ts1 * 1e-9
        self.outbox.encoders[self.component].timesync_send(0, ts1)
        self.outbox.sent()

    def on_timesync(self, msg: Any, now: float) -> None:
        """A TIMESYNC from the vehicle: answer its request, or take the answer to one of ours."""
        if msg.tc1 == 0:
            enc = self.outbox.encoder(self.component)
            if enc is not None:
                enc.timesync_send(time.monotonic_ns(), msg.ts1)
                self.outbox.sent()
            return
        t_send = self._pending.pop(int(msg.ts1), None)
        if t_send is None:
            return  # an answer to somebody else's request
        if self.clock.add_timesync(t_send, now, msg.tc1 * 1e-9):
            self.counters["timesync_samples"] += 1
