"""TIMESYNC exchange alone: the request pace, which answers count, and answering the autopilot."""

from __future__ import annotations

import collections
import time
from types import SimpleNamespace

from mavlink_bridge.link_state import Outbox
from mavlink_bridge.timesync import ClockMapper
from mavlink_bridge.timesync_exchange import TimesyncExchange


class Encoder:
    """Records timesync_send(tc1, ts1) calls instead of writing them to a socket."""

    def __init__(self) -> None:
        self.sent: list[tuple[int, int]] = []

    def timesync_send(self, tc1: int, ts1: int) -> None:
        self.sent.append((tc1, ts1))


def make(interval_s: float = 2.0):
    counters: collections.Counter[str] = collections.Counter()
    out = Outbox(counters)
    enc = out.encoders[191] = Encoder()
    clock = ClockMapper()
    return TimesyncExchange(interval_s, clock, out, 191, counters), enc, clock, counters


def answer(ts1: int, autopilot_s: float = 123.0):
    return SimpleNamespace(tc1=int(autopilot_s * 1e9), ts1=ts1)


def test_quick_requests_until_five_samples_then_the_configured_pace():
    ts, enc, clock, counters = make(interval_s=2.0)
    now = time.monotonic()
    paces = []
    for _ in range(7):
        ts.tick(now)
        ts.tick(now + 0.01)  # not due yet: no second request
        tc1, ts1 = enc.sent[-1]
        assert tc1 == 0  # a request
        ts.on_timesync(answer(ts1), time.monotonic())
        paces.append(round(ts.next_due - now, 3))
        now = ts.next_due
    assert len(enc.sent) == 7 and counters["timesync_samples"] == 7
    assert paces == [0.1] * 5 + [2.0] * 2
    assert clock.offset()[1] == "timesync" and counters["tx_messages"] == 7


def test_only_answers_to_our_own_requests_count_and_each_counts_once():
    ts, enc, clock, counters = make()
    ts.tick(time.monotonic())
    ts1 = enc.sent[-1][1]
    ts.on_timesync(answer(ts1 + 1), time.monotonic())  # somebody else's request
    assert counters["timesync_samples"] == 0 and clock.offset() is None
    ts.on_timesync(answer(ts1), time.monotonic())
    ts.on_timesync(answer(ts1), time.monotonic())  # a duplicate
    assert counters["timesync_samples"] == 1
    ts.restart()  # link up again: request at once
    assert ts.next_due == 0.0


def test_the_autopilot_syncing_to_us_gets_our_clock_back():
    ts, enc, _, counters = make()
    before = time.monotonic_ns()
    ts.on_timesync(SimpleNamespace(tc1=0, ts1=4242), time.monotonic())
    ((ours, theirs),) = enc.sent
    assert theirs == 4242 and before <= ours <= time.monotonic_ns()
    assert counters["tx_messages"] == 1 and counters["timesync_samples"] == 0
