"""A garbage UDP flood on the MAVLink port: the link stays up, and the summary says attitude starved."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from app.runtime.attitude_starvation import StarvationMeter
from sim_fixtures.netns import run_python_isolated

SCRIPT = Path(__file__).parent / "netns_scripts" / "flood_run.py"


def _flood(tmp_path, seconds: float) -> dict:
    r = run_python_isolated(SCRIPT, str(tmp_path), str(seconds), timeout=seconds + 90)
    assert r.returncode == 0, r.stderr[-3000:]
    return json.loads(r.stdout.strip().splitlines()[-1])


def _check(out: dict) -> None:
    mav = out["mavlink"]
    assert mav["rx"]["bad"] > 1000  # the flood arrived (bounded: loopback, own namespace, fixed time)
    # the autopilot was heard all along (attitude trickled in): the case that used to pass silently
    assert mav["rx"]["ok"] > 20 and mav["system_id"] == 1
    starved = [w for w in out["warnings"] if w.startswith("attitude starved")]
    assert starved, out["warnings"]
    assert "rx bad" in starved[0]  # the warning carries the counters that explain it


def test_garbage_flood_gives_attitude_starved_warning(tmp_path):
    _check(_flood(tmp_path, 8.0))


@pytest.mark.slow
def test_30s_garbage_flood_gives_attitude_starved_warning(tmp_path):
    _check(_flood(tmp_path, 30.0))


def test_meter_counts_only_link_up_frames():
    up = [True]
    m = StarvationMeter(lambda: up[0], rate_hz=lambda: 50.0, requested_hz=50.0)
    for i in range(100):
        up[0] = i < 50
        m.note(i % 4 == 0)  # 75 % of the frames without attitude
    assert m.frames_link_up == 50 and m.warning() is not None
    ok = StarvationMeter(lambda: True, rate_hz=lambda: 48.0, requested_hz=50.0)
    for _ in range(100):
        ok.note(True)
    assert ok.warning() is None
    slow = StarvationMeter(lambda: True, rate_hz=lambda: 5.0, requested_hz=50.0)
    for _ in range(100):
        slow.note(True)
    assert "5.0 Hz (median) of the 50 Hz" in slow.warning()
