"""A second MAVLink endpoint straight to the ground station, for what the autopilot will not pass on.

ArduPilot never forwards ADSB_VEHICLE between its links (``MAVLink_routing.cpp``); with
``ADSB_TYPE`` = 1 it keeps the targets for its own avoidance and re-sends them only on a link whose
ADS-B stream rate (``SRn_ADSB``, 0 by default on Copter) is set, and only within its 10 km list
radius. So the bridge copies chosen messages (ADSB_VEHICLE by default) onto this endpoint, e.g.
``udpout:GCS_IP:14550`` (QGC's default UDP port), with a 1 Hz onboard-controller heartbeat under
the vehicle's system id: QGC accepts any message of a known system id on any link, and the
heartbeat keeps that link from being reported lost. It runs on the bridge thread.
"""

from __future__ import annotations

import collections
import contextlib
import logging
import math

from mavlink_bridge.mav import connect, new_encoder
from mavlink_bridge.mav import mavlink2 as M

log = logging.getLogger(__name__)


class GcsLink:
    """Copies chosen outgoing messages to a second pymavlink endpoint (reconnects when it fails)."""

    def __init__(
        self, url: str, message_names: tuple[str, ...] | list[str], component_id: int, retry_s: float = 2.0
    ) -> None:
        self.url = url
        self.msg_ids = set()
        for name in message_names:
            mid = getattr(M, f"MAVLINK_MSG_ID_{name}", None)
            if mid is None:
                raise ValueError(f"unknown MAVLink message {name!r}")
            self.msg_ids.add(mid)
        self.component_id = component_id
        self.retry_s = retry_s
        self.counters: collections.Counter[str] = collections.Counter()
        self._conn = None
        self._enc: dict[int, object] = {}
        self._system_id: int | None = None
        self._next_try = -math.inf
        self._next_hb = -math.inf

    def _open(self, now: float, system_id: int) -> bool:
        if self._conn is not None and self._system_id == system_id:
            return True
        if now < self._next_try:
            return False
        self.close()
        try:
            self._conn = connect(self.url, system_id, self.component_id)
        except Exception as exc:  # a bad host or a port in use: keep the main link running
            self.counters["gcs_connect_failures"] += 1
            self._next_try = now + self.retry_s
            log.warning("MAVLink GCS endpoint %s: cannot open (%s)", self.url, exc)
            return False
        self._system_id = system_id
        self._enc = {}
        log.info("MAVLink GCS endpoint %s open", self.url)
        return True

    def _encoder(self, comp: int):
        enc = self._enc.get(comp)
        if enc is None:
            enc = self._enc[comp] = new_encoder(self._conn, self._system_id, comp)
        return enc

    def tick(self, now: float, system_id: int | None) -> None:
        """Heartbeat and drain what the GCS sends (it is not acted on); call from the bridge thread."""
        if system_id is None or not self._open(now, system_id):
            return
        try:
            if now >= self._next_hb:
                self._next_hb = now + 1.0
                self._encoder(self.component_id).heartbeat_send(
                    M.MAV_TYPE_ONBOARD_CONTROLLER, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE
                )
                self.counters["gcs_tx"] += 1
            for _ in range(100):
                if self._conn.recv_msg() is None:
                    break
                self.counters["gcs_rx"] += 1
        except OSError as exc:
            self._fail(now, exc)

    def forward(self, comp: int, message) -> None:
        """Send a copy of ``message`` (from our component ``comp``) when its type is chosen."""
        if self._conn is None or message.get_msgId() not in self.msg_ids:
            return
        try:
            self._encoder(comp).send(message)
            self.counters["gcs_tx"] += 1
        except OSError as exc:
            self._fail(0.0, exc)

    def _fail(self, now: float, exc: Exception) -> None:
        self.counters["gcs_errors"] += 1
        log.warning("MAVLink GCS endpoint %s failed (%s); reopening", self.url, exc)
        self.close()
        self._next_try = now + self.retry_s

    def close(self) -> None:
        conn, self._conn = self._conn, None
        self._enc = {}
        if conn is not None:
            with contextlib.suppress(Exception):
                conn.close()

    def status(self) -> dict:
        return {"url": self.url, "open": self._conn is not None, **self.counters}
