"""The received-rate watch: a stream below half its accepted rate for > 2 s is asked for again."""

from __future__ import annotations

import pytest

from mavlink_bridge.rate_watch import RateWatch


def feed(w: RateWatch, mid: int, t0: float, t1: float, hz: float) -> None:
    k = 0
    while t0 + k / hz < t1:
        w.on_message(mid, t0 + k / hz)
        k += 1


def test_a_stream_reset_to_4_hz_is_due_after_2_s_once_warned_then_rate_limited():
    w = RateWatch()
    w.reset({30: ("ATTITUDE", 50.0)})
    w.accepted(30, 0.0)
    feed(w, 30, 0.0, 3.0, 50.0)
    assert w.received_hz(30, 3.0) == pytest.approx(50.0, abs=1.0) and w.due(3.0) == []
    feed(w, 30, 3.0, 12.0, 4.0)  # a REQUEST_DATA_STREAM reset it at t = 3 s
    assert w.due(4.1) == []  # low, but not yet for 2 s
    assert w.due(5.9) == []
    ((mid, text),) = w.due(6.2)
    assert mid == 30 and "ATTITUDE arrives at 4.0 Hz, 50 Hz was asked" in text
    assert w.due(6.3) == []  # rate-limited
    ((mid, text),) = w.due(11.3)
    assert text == ""  # warned once only
    st = w.status(11.3)["ATTITUDE"]
    assert st["requested_hz"] == 50.0 and st["received_hz"] == pytest.approx(4.0, abs=1.0)
    assert st["rerequests"] == 2


def test_a_recovered_stream_is_left_alone_and_an_unaccepted_one_is_not_judged():
    w = RateWatch()
    w.reset({30: ("ATTITUDE", 50.0), 285: ("GIMBAL_DEVICE_ATTITUDE_STATUS", 20.0)})
    w.accepted(30, 0.0)
    feed(w, 30, 0.0, 10.0, 30.0)  # 30 of 50 Hz: more than half
    assert w.due(10.0) == []
    assert w.status(10.0)["GIMBAL_DEVICE_ATTITUDE_STATUS"]["received_hz"] == 0.0


def test_a_stream_that_never_arrives_is_asked_for_with_a_growing_pause():
    w = RateWatch()
    w.reset({285: ("GIMBAL_DEVICE_ATTITUDE_STATUS", 20.0)})
    w.accepted(285, 0.0)
    times = []
    for k in range(1, 1200):  # 2 min in 0.1 s steps
        t = k / 10
        due = w.due(t)
        if due:
            times.append(t)
            if len(times) == 1:
                assert "never arrives" in due[0][1]
    gaps = [round(b - a) for a, b in zip(times, times[1:], strict=False)]
    assert times[0] == 5.0 and gaps[:3] == [5, 10, 20] and max(gaps) <= 60
