"""The autopilot link's life: open and close the connection, heartbeats in and out, up and down.

Opening sets up signing and the UDP peer gate and, once the vehicle's system id is known, the
encoders of our two components (onboard computer and camera), which send a HEARTBEAT each per
``heartbeat_interval_s``. An autopilot heartbeat (adopted by ``vehicle_identity``) brings the link
up; no autopilot message for ``link_timeout_s`` takes it down. Listeners hear each change; what
the rest of the bridge does on a change (resync the clock, request the streams again) is the
``on_up`` / ``on_down`` callables the bridge passes in.
"""

from __future__ import annotations

import collections
import contextlib
import logging
from collections.abc import Callable
from typing import Any

from mavlink_bridge.command_policy import CommandPolicy
from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.link_state import LinkState, Outbox
from mavlink_bridge.mav import connect, new_encoder, signing_secret
from mavlink_bridge.mav import mavlink2 as M
from mavlink_bridge.udp_peers import PeerGate
from mavlink_bridge.vehicle_identity import VehicleIdentity

log = logging.getLogger(__name__)

LinkListener = Callable[[str, bool], None]


class LinkLife:
    """Owns the pymavlink connection and the link-up state in ``state``."""

    def __init__(
        self,
        cfg: MavlinkConfig,
        state: LinkState,
        outbox: Outbox,
        counters: collections.Counter[str],
        identity: VehicleIdentity,
        policy: CommandPolicy,
        on_up: Callable[[], None],
        on_down: Callable[[], None],
    ) -> None:
        self.cfg = cfg
        self.state = state
        self.outbox = outbox
        self.counters = counters
        self.identity = identity
        self.policy = policy
        self._on_up = on_up
        self._on_down = on_down
        self.conn: Any = None
        self.gate: PeerGate | None = None
        self.listeners: list[LinkListener] = []
        self.next_heartbeat = 0.0

    # ----------------------------------------------------------------- connection
    def open(self) -> bool:
        """Open the connection (False, counted, when it cannot be opened now)."""
        cfg = self.cfg
        sysid = self.state.system_id or 1
        try:
            conn = connect(cfg.url, sysid, cfg.onboard_component_id)
        except Exception as exc:
            self.counters["connect_failures"] += 1
            log.debug("MAVLink connect %s failed: %s", cfg.url, exc)
            return False

        def _gone():
            raise ConnectionError("peer closed the connection")

        # pymavlink's TCP link swallows EOF when autoreconnect is off; make it visible.
        conn.handle_eof = _gone
        conn.handle_disconnect = _gone
        if cfg.signing_key:
            allow = (lambda mav, msg_id: True) if cfg.accept_unsigned else None
            conn.setup_signing(
                signing_secret(cfg.signing_key.get_secret_value()),
                sign_outgoing=True,
                allow_unsigned_callback=allow,
                link_id=cfg.signing_link_id,
            )
        self.conn = conn
        self.gate = PeerGate(conn)  # udpin: answer only senders that passed the bridge's checks
        self.outbox.encoders = {}
        if self.state.system_id is not None:
            self.make_encoders()
        self.counters["connects"] += 1
        log.info("MAVLink connection %s open", cfg.url)
        return True

    def make_encoders(self) -> None:
        """Encoders for our components under the vehicle's system id (each its own sequence)."""
        sysid = self.state.system_id
        assert self.conn is not None and sysid is not None
        self.conn.mav.srcSystem = sysid
        for comp in (self.cfg.onboard_component_id, self.cfg.camera_component_id):
            self.outbox.encoders[comp] = new_encoder(self.conn, sysid, comp)

    def close(self) -> None:
        """Close the connection (nothing can be sent until :meth:`open`)."""
        conn, self.conn = self.conn, None
        self.outbox.encoders = {}
        if conn is not None:
            with contextlib.suppress(Exception):
                conn.close()

    def trust_sender(self) -> None:
        """The message just received passed the checks: its sender may get our output (udpin)."""
        if self.gate is not None:
            self.gate.trust()

    # ----------------------------------------------------------------- up / down
    def set_link(self, up: bool) -> None:
        """Change the link state; tell the listeners, then the bridge (``on_up`` / ``on_down``)."""
        if up == self.state.link_up:
            return
        self.state.link_up = up
        for fn in list(self.listeners):
            try:
                fn("autopilot", up)
            except Exception:
                log.exception("MAVLink link listener failed")
        if up:
            self.counters["link_ups"] += 1
            log.info(
                "MAVLink autopilot link up (system %s component %s)",
                self.state.system_id,
                self.state.autopilot_component,
            )
            self._on_up()
        else:
            self.counters["link_losses"] += 1
            log.warning("MAVLink autopilot link down: attitude input stops, pipeline runs on optical flow")
            self._on_down()

    def on_heartbeat(self, msg: Any, src: int, comp: int, now: float) -> None:
        """A HEARTBEAT from someone else: the vehicle's autopilot keeps the link up."""
        verdict = self.identity.on_heartbeat(src, msg.type, msg.autopilot, now)
        if verdict == "adopted":
            self.state.system_id = src
            self.make_encoders()
        elif verdict != "vehicle":
            self.counters[f"heartbeats_{verdict}"] += 1
            gcs = msg.type == M.MAV_TYPE_GCS
            if gcs and self.policy.refusal(src, self.state.system_id, msg._signed) is None:
                self.trust_sender()  # a ground station talking to us directly gets our heartbeats
            return
        self.trust_sender()
        self.state.autopilot_component = comp
        self.state.last_ap_rx = now
        self.set_link(True)

    def check_timeout(self, now: float) -> None:
        """Take the link down when the autopilot has been silent for ``link_timeout_s``."""
        st = self.state
        if st.link_up and st.last_ap_rx is not None and now - st.last_ap_rx > self.cfg.link_timeout_s:
            self.set_link(False)

    def timeout_due(self) -> float | None:
        """When :meth:`check_timeout` would take the link down (None while it is down)."""
        st = self.state
        if st.link_up and st.last_ap_rx is not None:
            return st.last_ap_rx + self.cfg.link_timeout_s
        return None

    # ----------------------------------------------------------------- heartbeats out
    def heartbeats(self, now: float) -> None:
        """Our two HEARTBEATs when due (the outbox must be ready)."""
        if now < self.next_heartbeat:
            return
        self.next_heartbeat = now + self.cfg.heartbeat_interval_s
        self.outbox.encoders[self.cfg.onboard_component_id].heartbeat_send(
            M.MAV_TYPE_ONBOARD_CONTROLLER, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE
        )
        self.outbox.encoders[self.cfg.camera_component_id].heartbeat_send(
            M.MAV_TYPE_CAMERA, M.MAV_AUTOPILOT_INVALID, 0, 0, M.MAV_STATE_ACTIVE
        )
        self.outbox.sent(2)
