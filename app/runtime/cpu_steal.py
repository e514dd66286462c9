"""How much CPU time the hypervisor took from this virtual machine during a run or a benchmark.

On a shared cloud VM the host runs other guests on "our" cores: Linux counts the time a vCPU was
ready but not running as *steal* (the 8th field of the ``cpu`` line of ``/proc/stat``). The load
average does not show it, and latency measured while a third of the CPU is stolen says more about
the neighbours than about the pipeline (2026-12-18, a 2-vCPU VM: the same build measured 17 fps at
10 % steal and 11.5 fps at 28 %). A run's summary and each timed row of the stage benchmark say how
much was stolen.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

_STAT = Path("/proc/stat")
_STEAL_FIELD = 7  # user nice system idle iowait irq softirq steal guest guest_nice
# More stolen than this and a latency figure is about the host, not the pipeline: the run's summary
# and the stage benchmark's verdict say so.
STEAL_WARN = 0.05


@dataclass(frozen=True)
class CpuTimes:
    """Aggregate CPU times (clock ticks) of every core at one moment."""

    total: int
    steal: int


def cpu_times(stat_path: Path = _STAT) -> CpuTimes | None:
    """The ``cpu`` line of ``/proc/stat`` now; None where there is none (not Linux, no procfs)."""
    try:
        with open(stat_path) as f:
            first = f.readline().split()
    except OSError:
        return None
    if not first or first[0] != "cpu":
        return None
    try:
        ticks = [int(v) for v in first[1:]]
    except ValueError:
        return None
    # guest time is already inside user time: counting it twice would shrink the steal share.
    total = sum(ticks[:8])
    return CpuTimes(total, ticks[_STEAL_FIELD] if len(ticks) > _STEAL_FIELD else 0)


def steal_share(start: CpuTimes | None, end: CpuTimes | None) -> float | None:
    """Fraction (0..1) of all CPU time between two readings that the hypervisor stole; None if unknown."""
    if start is None or end is None:
        return None
    total = end.total - start.total
    if total <= 0:
        return None
    return max(0.0, min(1.0, (end.steal - start.steal) / total))


def steal_note(share: float | None) -> str:
    """A phrase for a table or footer: "steal 12 %" or "steal unknown"."""
    return "steal unknown" if share is None else f"steal {100.0 * share:.0f} %"
