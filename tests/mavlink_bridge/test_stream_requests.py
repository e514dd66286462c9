"""SET_MESSAGE_INTERVAL service alone: which stream is requested next, given ACKs, silence and the
received rates (no socket: the sender records what would go on the wire)."""

from __future__ import annotations

import collections
import time
from types import SimpleNamespace

from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.mav import mavlink2 as M
from mavlink_bridge.rate_watch import RateWatch
from mavlink_bridge.stream_requests import StreamRequests

ATT, GIM, POS, SYS = (
    M.MAVLINK_MSG_ID_ATTITUDE,
    M.MAVLINK_MSG_ID_GIMBAL_DEVICE_ATTITUDE_STATUS,
    M.MAVLINK_MSG_ID_GLOBAL_POSITION_INT,
    M.MAVLINK_MSG_ID_SYSTEM_TIME,
)


def make(**cfg_kw):
    sent: list[tuple[int, int, float]] = []  # (confirmation, msg id, interval us)
    counters: collections.Counter[str] = collections.Counter()
    acks: collections.Counter[str] = collections.Counter()
    cfg = MavlinkConfig(url="udpin:127.0.0.1:1", **cfg_kw)
    sr = StreamRequests(cfg, RateWatch(), counters, acks, lambda *a: sent.append(a))
    return sr, sent, counters, acks


def ack(result: int, command: int = M.MAV_CMD_SET_MESSAGE_INTERVAL, target_system: int = 0):
    return SimpleNamespace(command=command, result=result, target_system=target_system)


def test_one_request_in_flight_resent_until_acked_then_given_up_and_the_next_stream_follows():
    sr, sent, _, _ = make(gimbal_rate_hz=0.0, command_ack_timeout_s=0.5, command_retries=2)
    assert [s.msg_id for s in sr.streams.values()] == [ATT, POS, SYS]  # rate 0: left alone
    assert sr.next_due(10.0) == 10.0  # something is pending: due now
    for t in (10.0, 10.2, 10.49):  # one request, then silence within the ACK timeout
        sr.tick(t)
    assert sent == [(0, ATT, 20000.0)]
    assert sr.next_due(10.49) == 10.5
    for t in (10.5, 11.0):  # resent each timeout, confirmation counting up
        sr.tick(t)
    assert sent[1:] == [(1, ATT, 20000.0), (2, ATT, 20000.0)]
    sr.tick(11.5)  # 3 tries > 2 retries: ATTITUDE gives up, GLOBAL_POSITION_INT goes at once
    assert sr.streams[ATT].state == "no_ack" and sent[-1] == (0, POS, 100000.0)
    assert sr.status({})["ATTITUDE"] == {"rate_hz": 50.0, "state": "no_ack", "attempts": 3}


def test_ack_outcomes_settle_the_request_in_flight_and_foreign_acks_are_ignored():
    sr, sent, _, acks = make(command_ack_timeout_s=0.5)
    sr.tick(0.0)
    sr.on_ack(ack(M.MAV_RESULT_ACCEPTED, command=M.MAV_CMD_REQUEST_MESSAGE), 1)  # another command
    sr.on_ack(ack(M.MAV_RESULT_ACCEPTED, target_system=7), 1)  # to another system
    assert sr.inflight is sr.streams[ATT] and not acks
    sr.on_ack(ack(M.MAV_RESULT_TEMPORARILY_REJECTED), 1)  # waits for the timeout, then resends
    sr.tick(0.1)
    assert len(sent) == 1
    sr.tick(0.5)
    assert sent[-1] == (1, ATT, 20000.0)
    sr.on_ack(ack(M.MAV_RESULT_ACCEPTED, target_system=1), 1)
    assert sr.streams[ATT].state == "accepted" and sr.inflight is None
    sr.tick(0.6)  # the gimbal next; IN_PROGRESS restarts its wait (no resend at the old timeout)
    assert sent[-1] == (0, GIM, 50000.0)
    sr.on_ack(ack(M.MAV_RESULT_IN_PROGRESS), 1)
    assert sr.inflight.t_sent > 0.6
    sr.on_ack(ack(M.MAV_RESULT_DENIED), 1)  # a refusal is final: the next stream goes
    assert sr.streams[GIM].state == "rejected:denied"
    sr.tick(0.7)
    assert sent[-1] == (0, POS, 100000.0)
    assert acks == {"accepted": 1, "temporarily_rejected": 1, "in_progress": 1, "denied": 1}


def test_a_stream_falling_below_half_its_rate_is_requested_again_from_the_first_try():
    sr, sent, counters, _ = make(gimbal_rate_hz=0.0, position_rate_hz=0.0, system_time_rate_hz=0.0)
    t0 = time.monotonic()  # the ACK stamps acceptance with the host clock
    sr.tick(t0)
    sr.on_ack(ack(M.MAV_RESULT_ACCEPTED), 1)
    t, n_requests = t0, len(sent)
    while t < t0 + 3.0:  # 50 Hz as asked: nothing to do
        t += 0.02
        sr.rate_watch.on_message(ATT, t)
        sr.tick(t)
    assert len(sent) == n_requests and sr.streams[ATT].state == "accepted"
    while t < t0 + 8.0:  # a GCS's stream request cut it to 4 Hz
        t += 0.25
        sr.rate_watch.on_message(ATT, t)
        sr.tick(t)
        if len(sent) > n_requests:
            break
    assert t - (t0 + 3.0) > 2.0  # low for more than 2 s first
    assert sent[-1] == (0, ATT, 20000.0) and sr.streams[ATT].attempts == 1
    assert counters["rate_rerequests"] == 1 and counters["rate_warnings"] == 1
    # That request now waits for its ACK: no second one goes out meanwhile.
    sr.tick(t + 0.1)
    assert len(sent) == n_requests + 1


def test_restart_and_a_lost_link_forget_the_request_in_flight():
    sr, sent, _, _ = make(command_ack_timeout_s=0.5)
    sr.tick(0.0)
    sr.on_ack(ack(M.MAV_RESULT_ACCEPTED), 1)
    sr.tick(0.1)
    assert sr.inflight is sr.streams[GIM]
    sr.link_lost()
    assert sr.inflight is None and sr.next_due(0.2) == 0.2  # gimbal still "sent": POS is pending
    sr.restart()  # a reboot: every stream from the first try
    assert all(s.state == "pending" and s.attempts == 0 for s in sr.streams.values())
    sr.tick(0.3)
    assert sent[-1] == (0, ATT, 20000.0)
