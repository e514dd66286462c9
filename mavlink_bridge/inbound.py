"""Everything the bridge receives: which part handles each message, and the timestamped telemetry.

:class:`InboundRouter` drops what is undecodable, our own echo and other systems' telemetry
(counted), sends heartbeats to the link's life, commands to the camera commands and the rest by
type. :class:`TelemetryIntake` checks ATTITUDE / GIMBAL_DEVICE_ATTITUDE_STATUS /
GLOBAL_POSITION_INT / SYSTEM_TIME (impossible values, ``time_boot_ms`` against the boot clock),
decodes them onto host time and pushes them into the pipeline's buffers. A message that raises is
counted and ignored: one bad message never stops the link.
"""

from __future__ import annotations

import collections
import logging
import time
from collections.abc import Callable
from typing import Any, Protocol

from mavlink_bridge.attitude_guard import attitude_msg_problem, quaternion_problem
from mavlink_bridge.boot_clock import BootClockWatch
from mavlink_bridge.camera_commands import CameraCommands
from mavlink_bridge.link_counters import RateMeter
from mavlink_bridge.link_life import LinkLife
from mavlink_bridge.link_state import LinkState
from mavlink_bridge.rate_watch import RateWatch
from mavlink_bridge.stream_requests import StreamRequests
from mavlink_bridge.telemetry import TelemetryDecoder
from mavlink_bridge.timesync import ClockMapper
from mavlink_bridge.timesync_exchange import TimesyncExchange

log = logging.getLogger(__name__)


class PushTarget(Protocol):
    """Anything with ``push`` (``perception.egomotion.AttitudeBuffer``, a list-backed test double)."""

    def push(self, item: Any) -> None: ...


class TelemetryIntake:
    """Checks, decodes and pushes the vehicle's timestamped telemetry; ``on_reboot`` runs when the
    autopilot's clock went back and SYSTEM_TIME agrees (after the clock mapping was reset)."""

    def __init__(
        self,
        decoder: TelemetryDecoder,
        clock: ClockMapper,
        boot_clock: BootClockWatch,
        attitude_buffer: PushTarget | None,
        position_buffer: PushTarget | None,
        attitude_rate: RateMeter,
        counters: collections.Counter[str],
        rejections: collections.Counter[str],
        on_reboot: Callable[[], None],
    ) -> None:
        self.decoder = decoder
        self.clock = clock
        self.boot_clock = boot_clock
        self.attitude_buffer = attitude_buffer
        self.position_buffer = position_buffer
        self.attitude_rate = attitude_rate
        self.counters = counters
        self.rejections = rejections  # impossible values, by reason
        self._on_reboot = on_reboot
        self._last_pushed: dict[str, float] = {}

    def on_attitude(self, msg: Any, now: float) -> None:
        if self._rejected("attitude", attitude_msg_problem(msg)) or not self._on_timestamped(msg, now):
            return
        att = self.decoder.on_attitude(msg)
        if att is not None and self.attitude_buffer is not None:
            self._push("attitude", self.attitude_buffer, att)

    def on_gimbal(self, msg: Any, now: float) -> None:
        if self._rejected("gimbal", quaternion_problem(msg.q)) or not self._on_timestamped(msg, now):
            return
        if self.decoder.on_gimbal(msg):
            self.counters["gimbal_rx"] += 1

    def on_position(self, msg: Any, now: float) -> None:
        if not self._on_timestamped(msg, now):
            return
        pos = self.decoder.on_position(msg)
        if pos is not None and self.position_buffer is not None:
            self._push("position", self.position_buffer, pos)

    def on_system_time(self, msg: Any, now: float) -> None:
        self._on_timestamped(msg, now, system_time=True)

    def _push(self, kind: str, buf: PushTarget, item: Any) -> None:
        # Buffers want strictly increasing times: a repeated time_boot_ms (or the mapping moving
        # back by more than a sample period while it converges) would only be rejected there.
        last = self._last_pushed.get(kind)
        if last is not None and item.timestamp <= last:
            self.counters[f"{kind}_not_newer"] += 1
            return
        self._last_pushed[kind] = item.timestamp
        buf.push(item)
        if kind == "attitude":
            self.attitude_rate.tick(time.monotonic())
        self.counters[f"{kind}_pushed"] += 1

    def _rejected(self, kind: str, why: str | None) -> bool:
        """Count an impossible value (``why``) of a ``kind`` message; True when it was one."""
        if why is None:
            return False
        self.rejections[f"{kind}_{why}"] += 1
        return True

    def _on_timestamped(self, msg: Any, now: float, system_time: bool = False) -> bool:
        """Check ``time_boot_ms`` against the boot clock; False when the message must be dropped."""
        boot_s = msg.time_boot_ms / 1000.0
        verdict = self.boot_clock.observe(boot_s, now, system_time)
        if verdict == "reboot":
            self.counters["autopilot_reboots"] += 1
            log.warning(
                "MAVLink: autopilot clock went back and SYSTEM_TIME agrees (reboot); "
                "re-syncing and re-requesting streams"
            )
            self.clock.reset()
            self.decoder.reset()
            self._on_reboot()
        elif verdict != "ok":
            self.rejections[verdict] += 1
            return False
        self.clock.observe_arrival(boot_s, now)
        return True


class InboundRouter:
    """Routes each received message to the part that handles it."""

    def __init__(
        self,
        own_components: tuple[int, ...],
        state: LinkState,
        counters: collections.Counter[str],
        link: LinkLife,
        commands: CameraCommands,
        telemetry: TelemetryIntake,
        timesync: TimesyncExchange,
        streams: StreamRequests,
        rate_watch: RateWatch,
    ) -> None:
        self.own_components = own_components
        self.state = state
        self.counters = counters
        self.link = link
        self.commands = commands
        self.rate_watch = rate_watch
        self._by_type: dict[str, Callable[[Any, float], None]] = {
            "ATTITUDE": telemetry.on_attitude,
            "GIMBAL_DEVICE_ATTITUDE_STATUS": telemetry.on_gimbal,
            "GLOBAL_POSITION_INT": telemetry.on_position,
            "SYSTEM_TIME": telemetry.on_system_time,
            "TIMESYNC": timesync.on_timesync,
            "COMMAND_ACK": lambda msg, now: streams.on_ack(msg, state.system_id),
        }

    def handle(self, msg: Any, now: float) -> None:
        """One received message (never raises)."""
        self.counters["rx_messages"] += 1
        try:
            mtype = msg.get_type()
            if mtype == "BAD_DATA" or mtype.startswith("UNKNOWN"):
                self.counters["rx_bad"] += 1
                return
            src, comp = msg.get_srcSystem(), msg.get_srcComponent()
            st = self.state
            if src == st.system_id and comp in self.own_components:
                return  # our own messages echoed by a router
            if mtype == "HEARTBEAT":
                self.link.on_heartbeat(msg, src, comp, now)
                return
            if mtype in ("COMMAND_LONG", "COMMAND_INT"):
                self.commands.on_command(msg, src, comp, now)
                return
            if src != st.system_id:
                self.counters["rx_foreign"] += 1
                return
            self.link.trust_sender()
            st.last_vehicle_rx = now
            if st.link_up and comp == st.autopilot_component:
                st.last_ap_rx = now  # any autopilot traffic proves the link (heartbeats are only 1 Hz)
            self.rate_watch.on_message(msg.get_msgId(), now)
            handler = self._by_type.get(mtype)
            if handler is not None:
                handler(msg, now)
        except Exception as exc:  # one bad message must never stop the link
            self.counters["rx_errors"] += 1
            log.debug("ignored MAVLink message %r: %s", msg, exc)
