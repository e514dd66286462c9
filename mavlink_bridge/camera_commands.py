"""COMMAND_LONG / COMMAND_INT to our components: camera protocol v2 requests and the TRACK commands.

A command for the camera component (or broadcast, when it is a camera command or asks for a
message the camera sends) is answered with a COMMAND_ACK from the camera; one for the onboard
component gets UNSUPPORTED. A command refused by ``command_policy`` gets no answer at all: a
stranger learns nothing and nothing is reflected back. TRACK_POINT / TRACK_RECTANGLE /
STOP_TRACKING pick the primary target (``targets.PrimarySelector``).
"""

from __future__ import annotations

import collections
import logging
import math
from collections.abc import Callable
from typing import Any

from mavlink_bridge.camera import LEGACY_REQUESTS, CameraInfo
from mavlink_bridge.command_policy import CommandPolicy
from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.link_state import LinkState, Outbox
from mavlink_bridge.mav import mavlink2 as M
from mavlink_bridge.targets import PrimarySelector

log = logging.getLogger(__name__)

_CAMERA_COMMANDS = {
    M.MAV_CMD_CAMERA_TRACK_POINT,
    M.MAV_CMD_CAMERA_TRACK_RECTANGLE,
    M.MAV_CMD_CAMERA_STOP_TRACKING,
}
_REFUSAL_LOG_S = 10.0  # at most one refusal warning per this many seconds


def _requested_message_id(param1: float) -> int | None:
    """The message id a REQUEST_MESSAGE's param1 names (a 24-bit id), None when it names none."""
    return int(param1) if math.isfinite(param1) and 0 <= param1 < 2**24 else None


class CameraCommands:
    """Answers the commands addressed to us; ``on_track`` runs after each accepted TRACK command."""

    def __init__(
        self,
        cfg: MavlinkConfig,
        state: LinkState,
        policy: CommandPolicy,
        camera: CameraInfo,
        selector: PrimarySelector,
        outbox: Outbox,
        counters: collections.Counter[str],
        trust_sender: Callable[[], None],
        on_track: Callable[[], None],
    ) -> None:
        self.cfg = cfg
        self.state = state
        self.policy = policy
        self.camera = camera
        self.selector = selector
        self.outbox = outbox
        self.counters = counters
        self._trust_sender = trust_sender
        self._on_track = on_track
        self._refusal_log_t = -math.inf

    def on_command(self, msg: Any, src: int, comp: int, now: float) -> None:
        """A COMMAND_LONG or COMMAND_INT from ``src``/``comp``."""
        system_id = self.state.system_id
        if msg.target_system not in (0, system_id) or system_id is None:
            return
        why = self.policy.refusal(src, system_id, bool(getattr(msg, "_signed", False)))
        if why is not None:
            # No ACK: a stranger learns nothing and gets nothing sent back (no reflection).
            self.counters[f"commands_refused_{why}"] += 1
            if now - self._refusal_log_t >= _REFUSAL_LOG_S:
                self._refusal_log_t = now
                log.warning("MAVLink: command %d from system %d/%d refused (%s)", msg.command, src, comp, why)
            return
        self._trust_sender()
        cam = self.cfg.camera_component_id
        tc = msg.target_component
        cmd = msg.command
        if tc == cam or (tc == 0 and (cmd in _CAMERA_COMMANDS or self._camera_provides(msg))):
            self._camera_command(msg, src, comp, now)
        elif tc == self.cfg.onboard_component_id:
            self._ack(self.cfg.onboard_component_id, cmd, M.MAV_RESULT_UNSUPPORTED, src, comp)

    def _camera_provides(self, msg: Any) -> bool:
        """A broadcast REQUEST_MESSAGE for a message the camera component sends (others stay silent:
        the autopilot or another component answers those)."""
        msg_id = _requested_message_id(msg.param1)
        if msg.command != M.MAV_CMD_REQUEST_MESSAGE or msg_id is None:
            return False
        return self.camera.message(msg_id, self.state.uptime_ms()) is not None

    def _ack(self, from_comp: int, cmd: int, result: int, src: int, comp: int) -> None:
        enc = self.outbox.encoder(from_comp)
        if enc is not None:
            enc.command_ack_send(cmd, result, 0, 0, src, comp)
            self.outbox.sent()

    def _camera_command(self, msg: Any, src: int, comp: int, now: float) -> None:
        cam = self.cfg.camera_component_id
        cmd = msg.command
        p = [float(msg.param1), float(msg.param2), float(msg.param3), float(msg.param4)]
        requested = _requested_message_id(p[0])
        if cmd == M.MAV_CMD_REQUEST_MESSAGE and requested is None:
            self._ack(cam, cmd, M.MAV_RESULT_DENIED, src, comp)  # no message id (found by the fuzz test)
            return
        if cmd == M.MAV_CMD_REQUEST_MESSAGE or cmd in LEGACY_REQUESTS:
            msg_id = requested if cmd == M.MAV_CMD_REQUEST_MESSAGE else LEGACY_REQUESTS[cmd]
            out = self.camera.message(msg_id, self.state.uptime_ms())
            self._ack(
                cam, cmd, M.MAV_RESULT_ACCEPTED if out is not None else M.MAV_RESULT_UNSUPPORTED, src, comp
            )
            if out is not None:
                self.outbox.send(cam, out)
            return
        if cmd == M.MAV_CMD_CAMERA_TRACK_POINT:
            if not all(0.0 <= v <= 1.0 for v in p[:2]):
                self._ack(cam, cmd, M.MAV_RESULT_DENIED, src, comp)
                return
            tid = self.selector.track_point(p[0], p[1], now)
        elif cmd == M.MAV_CMD_CAMERA_TRACK_RECTANGLE:
            if not all(0.0 <= v <= 1.0 for v in p):
                self._ack(cam, cmd, M.MAV_RESULT_DENIED, src, comp)
                return
            tid = self.selector.track_rectangle(*p, now)
        elif cmd == M.MAV_CMD_CAMERA_STOP_TRACKING:
            self.selector.stop()
            tid = None
        else:
            self._ack(cam, cmd, M.MAV_RESULT_UNSUPPORTED, src, comp)
            return
        self.counters["track_commands"] += 1
        log.info("MAVLink camera command %d from %d/%d: primary target %s", cmd, src, comp, tid)
        self._ack(cam, cmd, M.MAV_RESULT_ACCEPTED, src, comp)
        self._on_track()
