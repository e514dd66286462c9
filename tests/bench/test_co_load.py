"""bench stages --co-load: niced busy neighbours and a paced H.264 encoder beside the measurement."""

from __future__ import annotations

import os
import time
from pathlib import Path

from bench import co_load as co


def _children() -> dict[int, list[str]]:
    """Live child processes of this one: pid -> /proc/pid/stat fields."""
    me, out = os.getpid(), {}
    for d in os.listdir("/proc"):
        if d.isdigit():
            try:
                stat = Path(f"/proc/{d}/stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(stat[1]) == me and stat[0] != "Z":
                out[int(d)] = stat
    return out


def test_company_runs_niced_for_the_body_and_is_gone_after():
    before = set(_children())
    with co.co_load(2, (64, 48, 30.0)) as what:
        time.sleep(1.0)  # past interpreter start-up: the nice value shows in the stat line
        kids = {p: s for p, s in _children().items() if p not in before}
        time.sleep(0.5)
        later = _children()
    assert len(kids) == 3
    nices = sorted(int(s[16]) for s in kids.values())  # field 19 of /proc/pid/stat: nice
    own = os.nice(0)  # nice -n 15 adds to the priority the benchmark itself runs at
    assert nices == [own, min(own + 15, 19), min(own + 15, 19)]
    # Every neighbour is alive and works: runnable, or it has spent CPU time (a nice-19 process on a
    # loaded machine may wait its turn longer than the test looks; the paced encoder mostly sleeps).
    assert all(p in later and (later[p][0] == "R" or int(later[p][11]) + int(later[p][12]) > 0) for p in kids)
    assert what[0] == "2 busy nice -n 15 processes" and what[1].startswith("H.264 encoder 64x48")
    deadline = time.monotonic() + 5
    while set(_children()) & set(kids) and time.monotonic() < deadline:
        time.sleep(0.05)
    assert not set(_children()) & set(kids)


def test_no_company_starts_nothing():
    before = set(_children())
    with co.co_load(0) as what:
        assert what == [] and set(_children()) == before
