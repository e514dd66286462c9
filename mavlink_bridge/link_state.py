"""What the bridge's parts share: the link's few state values and the one way out.

:class:`LinkState` holds the values several parts read and only the link's life
(``link_life``) writes: the vehicle's system id, the autopilot's component, whether the link is
up and when the vehicle and the autopilot were last heard. :class:`Outbox` holds the encoders
of our two components and counts every message sent. Everything here runs on the bridge thread;
another thread only reads (``MavlinkBridge.status``).
"""

from __future__ import annotations

import collections
import time
from dataclasses import dataclass, field
from typing import Any


@dataclass
class LinkState:
    """The autopilot link as the bridge thread last saw it."""

    system_id: int | None  # the vehicle's (None until a heartbeat is adopted)
    autopilot_component: int
    link_up: bool = False
    last_ap_rx: float | None = None  # host monotonic of the autopilot's last message
    last_vehicle_rx: float | None = None  # ... of any message from the vehicle's system id
    t0: float = field(default_factory=time.monotonic)  # our boot: time_boot_ms counts from here

    def uptime_ms(self) -> int:
        """Our ``time_boot_ms`` (wraps at 32 bits like the field)."""
        return int((time.monotonic() - self.t0) * 1000) & 0xFFFFFFFF


class Outbox:
    """The encoders of our components on the open connection (empty while there is none, or no
    system id yet), and the ``tx_messages`` count.

    :meth:`send` also copies the message onto the ground-station link when there is one (it picks
    the types it forwards); the encoder calls (heartbeat, timesync, commands, acks, named values,
    status text) are for the autopilot link only.
    """

    def __init__(self, counters: collections.Counter[str], gcs_link: Any = None) -> None:
        self.counters = counters
        self.gcs_link = gcs_link
        self.encoders: dict[int, Any] = {}

    @property
    def ready(self) -> bool:
        """True when messages can go out (a connection and the vehicle's system id)."""
        return bool(self.encoders)

    def encoder(self, comp: int) -> Any | None:
        """Component ``comp``'s encoder, None when it cannot send now."""
        return self.encoders.get(comp)

    def sent(self, n: int = 1) -> None:
        """Count ``n`` messages written with an encoder directly."""
        self.counters["tx_messages"] += n

    def send(self, comp: int, message: Any) -> bool:
        """Send a built message as component ``comp`` (and copy it to the GCS link); False if not ready."""
        enc = self.encoders.get(comp)
        if enc is None:
            return False
        enc.send(message)
        self.counters["tx_messages"] += 1
        if self.gcs_link is not None:
            self.gcs_link.forward(comp, message)
        return True
