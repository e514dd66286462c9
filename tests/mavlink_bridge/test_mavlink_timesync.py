"""Autopilot boot time to host monotonic time."""

from __future__ import annotations

import pytest

from mavlink_bridge.timesync import ClockMapper

OFF = 1234.5  # host monotonic - autopilot boot time


def test_arrival_bound_until_timesync():
    c = ClockMapper()
    assert c.offset() is None and c.to_host(1.0) is None
    for k, lat in enumerate([0.020, 0.004, 0.011, 0.002, 0.030]):
        c.observe_arrival(10.0 + k, 10.0 + k + OFF + lat)
    off, src = c.offset()
    assert src == "arrival" and off == pytest.approx(OFF + 0.002)  # the fastest message bounds it


def test_timesync_interval_and_arrival_bound_combine():
    c = ClockMapper()
    # request at host 2000.000, answered at boot 765.501 (1 ms after it left), back at host 2000.010
    assert c.add_timesync(2000.000, 2000.010, 2000.001 - OFF)
    off, src = c.offset()
    assert src == "timesync" and abs(off - OFF) <= 0.005  # within half the round trip
    c.observe_arrival(800.0, 800.0 + OFF + 0.0004)  # a message that arrived 0.4 ms after it was stamped
    off, _ = c.offset()
    assert OFF - 0.001 <= off <= OFF + 0.0004
    assert c.best_rtt_s() == pytest.approx(0.010)


def test_implausible_samples_are_dropped():
    c = ClockMapper(max_rtt_s=0.5)
    assert not c.add_timesync(10.0, 9.0, 5.0)  # negative round trip
    assert not c.add_timesync(10.0, 11.0, 5.0)  # 1 s round trip
    assert not c.add_timesync(10.0, 10.01, 0.0)  # no autopilot time
    assert c.offset() is None


def test_reboot_resets():
    c = ClockMapper()
    c.check_reboot(100.0)
    c.add_timesync(2000.0, 2000.002, 2000.001 - OFF)
    assert not c.check_reboot(99.8)  # small reordering is not a reboot
    assert c.check_reboot(0.3)  # boot clock went back: rebooted
    assert c.offset() is None and c.resets == 1


def test_contradicting_bounds_fall_back_to_arrival():
    c = ClockMapper()
    c.add_timesync(2000.0, 2000.002, 2000.001 - OFF)
    c.observe_arrival(900.0, 900.0 + OFF - 0.5)  # the autopilot clock jumped 0.5 s ahead
    off, _ = c.offset()
    assert off == pytest.approx(OFF - 0.5)
