"""MAV_CMD_SET_MESSAGE_INTERVAL for the streams the bridge needs, and asking again when they fall.

One request is in flight at a time; it is resent after ``command_ack_timeout_s`` without a
COMMAND_ACK (``command_retries`` times, then the stream is marked ``no_ack``). IN_PROGRESS restarts
the wait, TEMPORARILY_REJECTED waits for the resend, any other refusal is final until the next
restart. :class:`RateWatch` says when an accepted stream arrives too slowly; it is then requested
again from the first try. Rates are per link and lost on an autopilot reboot, so the bridge
calls :meth:`StreamRequests.restart` on every link-up and reboot.
"""

from __future__ import annotations

import collections
import logging
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.link_state import LinkState, Outbox
from mavlink_bridge.mav import mavlink2 as M
from mavlink_bridge.rate_watch import RateWatch

log = logging.getLogger(__name__)

REQUESTED_STREAMS = (
    ("ATTITUDE", M.MAVLINK_MSG_ID_ATTITUDE, "attitude_rate_hz"),
    ("GIMBAL_DEVICE_ATTITUDE_STATUS", M.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS, "gimbal_rate_hz"),
    ("GLOBAL_POSITION_INT", M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT, "position_rate_hz"),
    ("SYSTEM_TIME", M.MAVLINK_MSG_ID_SYSTEM_TIME, "system_time_rate_hz"),
)
_RESULT_NAMES = {v.name.removeprefix("MAV_RESULT_").lower(): k for k, v in M.enums["MAV_RESULT"].items()}
_RESULT_BY_VALUE = {v: k for k, v in _RESULT_NAMES.items()}

# send(confirmation, msg_id, interval_us): write one SET_MESSAGE_INTERVAL to the autopilot
IntervalSender = Callable[[int, int, float], None]


@dataclass
class StreamRequest:
    """One requested stream and where its request stands."""

    name: str
    msg_id: int
    rate_hz: float
    state: str = "pending"  # pending | sent | accepted | rejected:<result> | no_ack
    attempts: int = 0
    t_sent: float = 0.0


def interval_sender(outbox: Outbox, link: LinkState, component: int) -> IntervalSender:
    """SET_MESSAGE_INTERVAL as COMMAND_LONG from ``component`` to the vehicle's autopilot."""

    def send(confirmation: int, msg_id: int, interval_us: float) -> None:
        outbox.encoders[component].command_long_send(
            link.system_id,
            link.autopilot_component,
            M.MAV_CMD_SET_MESSAGE_INTERVAL,
            confirmation,
            float(msg_id),
            interval_us,
            0,
            0,
            0,
            0,
            0,
        )
        outbox.sent()

    return send


class StreamRequests:
    """Which stream to request next, from the config's rates, the ACKs and the received rates."""

    def __init__(
        self,
        cfg: MavlinkConfig,
        rate_watch: RateWatch,
        counters: collections.Counter[str],
        acks: collections.Counter[str],
        send: IntervalSender,
    ) -> None:
        self.cfg = cfg
        self.rate_watch = rate_watch
        self.counters = counters
        self.acks = acks  # SET_MESSAGE_INTERVAL outcomes, by result name
        self._send = send
        self.streams = self._new_streams()
        self._watch()
        self.inflight: StreamRequest | None = None

    def _new_streams(self) -> dict[int, StreamRequest]:
        return {
            mid: StreamRequest(name, mid, float(getattr(self.cfg, key)))
            for name, mid, key in REQUESTED_STREAMS
            if getattr(self.cfg, key) > 0
        }

    def _watch(self) -> None:
        self.rate_watch.reset({mid: (s.name, s.rate_hz) for mid, s in self.streams.items()})

    def restart(self) -> None:
        """Request every stream again from the first try (link up, autopilot reboot)."""
        self.streams = self._new_streams()
        self._watch()
        self.inflight = None

    def link_lost(self) -> None:
        """Forget the request in flight (its ACK cannot come)."""
        self.inflight = None

    def tick(self, now: float) -> None:
        """With the link up: re-queue streams arriving too slowly, then send or resend one request."""
        self._rerequest_slow_streams(now)
        self._service(now)

    def next_due(self, now: float) -> float | None:
        """When :meth:`tick` has something to do (None: nothing to wait for)."""
        if self.inflight is not None:
            return self.inflight.t_sent + self.cfg.command_ack_timeout_s
        if any(x.state == "pending" for x in self.streams.values()):
            return now
        return None

    def _rerequest_slow_streams(self, now: float) -> None:
        """Ask again for a stream arriving below half its accepted rate (see ``rate_watch``)."""
        for mid, text in self.rate_watch.due(now):
            s = self.streams.get(mid)
            if s is None or s.state == "sent":
                continue
            if text:
                log.warning("MAVLink: %s", text)
                self.counters["rate_warnings"] += 1
            s.state, s.attempts = "pending", 0
            self.counters["rate_rerequests"] += 1

    def _service(self, now: float) -> None:
        s = self.inflight
        if s is not None and now - s.t_sent < self.cfg.command_ack_timeout_s:
            return
        if s is not None and s.attempts > self.cfg.command_retries:
            s.state = "no_ack"
            log.warning(
                "MAVLink: no COMMAND_ACK for SET_MESSAGE_INTERVAL %s after %d tries", s.name, s.attempts
            )
            self.inflight = s = None
        if s is None:
            s = next((x for x in self.streams.values() if x.state == "pending"), None)
            if s is None:
                return
            self.inflight = s
        s.attempts += 1
        s.state = "sent"
        s.t_sent = now
        self._send(min(s.attempts - 1, 255), s.msg_id, float(round(1e6 / s.rate_hz)))

    def on_ack(self, msg: Any, system_id: int | None) -> None:
        """A COMMAND_ACK from the vehicle: settle the request in flight."""
        tgt = getattr(msg, "target_system", 0)
        if tgt not in (0, system_id) or msg.command != M.MAV_CMD_SET_MESSAGE_INTERVAL:
            return
        s = self.inflight
        if s is None:
            return
        self.acks[str(_RESULT_BY_VALUE.get(msg.result, msg.result))] += 1
        if msg.result == M.MAV_RESULT_ACCEPTED:
            s.state = "accepted"
            self.inflight = None
            self.rate_watch.accepted(s.msg_id, time.monotonic())
        elif msg.result == M.MAV_RESULT_IN_PROGRESS:
            s.t_sent = time.monotonic()
        elif msg.result == M.MAV_RESULT_TEMPORARILY_REJECTED:
            pass  # the timeout resends
        else:
            s.state = f"rejected:{_RESULT_BY_VALUE.get(msg.result, msg.result)}"
            self.inflight = None
            log.warning("MAVLink: autopilot refused %s at %.1f Hz (%s)", s.name, s.rate_hz, s.state)

    def status(self, rates: dict[str, dict[str, Any]]) -> dict[str, dict[str, Any]]:
        """Each requested stream: its rate, request state, attempts, received rate and re-requests."""
        return {
            s.name: {
                "rate_hz": s.rate_hz,
                "state": s.state,
                "attempts": s.attempts,
                **{k: v for k, v in rates.get(s.name, {}).items() if k != "requested_hz"},
            }
            for s in self.streams.values()
        }
