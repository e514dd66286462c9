"""The bridge's counters in the shape users read (``summary.json`` ``mavlink``, Zenoh status ``mavlink``).

rx: ``ok`` (messages from the vehicle that were used or answered), ``bad`` (undecodable bytes,
bad CRC, unknown ids), ``foreign`` (other systems' telemetry); ``rejected``: impossible values and
timestamps by reason; ``acks``: outcomes of our SET_MESSAGE_INTERVAL requests; ``commands``:
camera commands obeyed and refused; ``attitude_rate_hz``: ATTITUDE samples reaching the buffer
over the last few seconds.
"""

from __future__ import annotations

import collections
from typing import Any


class RateMeter:
    """Events per second over the last ``window_s`` (bounded memory)."""

    def __init__(self, window_s: float = 2.0, max_events: int = 4096) -> None:
        self.window_s = window_s
        self._t: collections.deque[float] = collections.deque(maxlen=max_events)

    def tick(self, now: float) -> None:
        self._t.append(now)

    def rate(self, now: float) -> float:
        """Events per second in ``(now - window_s, now]``."""
        t = list(self._t)  # a copy: the bridge thread appends while another thread reads
        n = sum(1 for x in t if x > now - self.window_s)
        return n / self.window_s


def link_counters(
    counters: dict[str, int], rejections: dict[str, int], acks: dict[str, int]
) -> dict[str, Any]:
    """The user-facing counter block (see the module docstring) from the bridge's raw counters."""
    c = counters
    rx_total = c.get("rx_messages", 0)
    bad, foreign = c.get("rx_bad", 0), c.get("rx_foreign", 0)
    rejected = sum(rejections.values())
    return {
        "rx": {
            "total": rx_total,
            "ok": max(0, rx_total - bad - foreign - rejected - c.get("rx_errors", 0)),
            "bad": bad,
            "foreign": foreign,
            "errors": c.get("rx_errors", 0),
        },
        "rejected": dict(sorted(rejections.items())),
        "reboots": c.get("autopilot_reboots", 0),
        "link_ups": c.get("link_ups", 0),
        "link_losses": c.get("link_losses", 0),
        "acks": dict(sorted(acks.items())),
        "commands": {
            "accepted": c.get("track_commands", 0),
            "refused": {
                k.removeprefix("commands_refused_"): v
                for k, v in c.items()
                if k.startswith("commands_refused_")
            },
        },
        "heartbeats_other_autopilot": c.get("heartbeats_other", 0),
    }
