"""The received-rate watch: a stream below half its accepted rate for > 2 s is asked for again."""

from __future__ import annotations

import pytest

from mavlink_bridge.rate_watch import RateWatch


def run(w: RateWatch, mid: int, schedule, t_end: float, step: float = 0.01):
    """Advance time in ``step``s: arrivals at ``schedule(t)`` Hz, ``due()`` at every step.
    Returns [(t, due list)] for the steps where something was due."""
    out, t, next_arrival = [], 0.0, 0.0
    while t < t_end:
        t = round(t + step, 6)
        hz = schedule(t)
        while hz > 0 and next_arrival <= t:
            w.on_message(mid, next_arrival)
            next_arrival += 1.0 / hz
        if hz <= 0:
            next_arrival = t
        d = w.due(t)
        if d:
            out.append((t, d))
    return out


def test_a_stream_reset_to_4_hz_is_due_after_2_s_once_warned_then_rate_limited():
    w = RateWatch()
    w.reset({30: ("ATTITUDE", 50.0)})
    w.accepted(30, 0.0)
    # 50 Hz, then a REQUEST_DATA_STREAM resets it to 4 Hz at t = 3 s.
    due = run(w, 30, lambda t: 50.0 if t < 3.0 else 4.0, 12.0)
    times = [t for t, _ in due]
    assert 5.0 < times[0] < 6.5  # low from ~3.5 s (window), asked again after > 2 s
    assert "ATTITUDE arrives at 4.0 Hz, 50 Hz was asked" in due[0][1][0][1]
    assert all(d[0][1] == "" for _, d in due[1:])  # warned once only
    assert [round(b - a) for a, b in zip(times, times[1:], strict=False)] == [5]  # rate-limited
    st = w.status(12.0)["ATTITUDE"]
    assert st["requested_hz"] == 50.0 and st["received_hz"] == pytest.approx(4.0, abs=1.0)
    assert st["rerequests"] == 2


def test_a_recovered_stream_is_left_alone_and_an_unaccepted_one_is_not_judged():
    w = RateWatch()
    w.reset({30: ("ATTITUDE", 50.0), 285: ("GIMBAL_DEVICE_ATTITUDE_STATUS", 20.0)})
    w.accepted(30, 0.0)
    assert run(w, 30, lambda t: 30.0, 10.0) == []  # 30 of 50 Hz: more than half
    assert w.status(10.0)["GIMBAL_DEVICE_ATTITUDE_STATUS"]["received_hz"] == 0.0
    assert len(w.streams[30].arrivals) < 100  # only about a window is kept


def test_a_stream_that_never_arrives_is_asked_for_with_a_growing_pause():
    w = RateWatch()
    w.reset({285: ("GIMBAL_DEVICE_ATTITUDE_STATUS", 20.0)})
    w.accepted(285, 0.0)
    due = run(w, 285, lambda t: 0.0, 120.0, step=0.1)
    times = [t for t, _ in due]
    assert "never arrives" in due[0][1][0][1]
    gaps = [round(b - a) for a, b in zip(times, times[1:], strict=False)]
    assert times[0] == pytest.approx(5.0) and gaps[:3] == [5, 10, 20] and max(gaps) <= 60
