"""The hypervisor's share of CPU time is read from /proc/stat (the run summary and bench report it)."""

from __future__ import annotations

from app.runtime.cpu_steal import CpuTimes, cpu_times, steal_note, steal_share


def _stat(tmp_path, name, user, idle, steal, guest=0):
    p = tmp_path / name
    # user nice system idle iowait irq softirq steal guest guest_nice
    p.write_text(f"cpu  {user} 0 10 {idle} 0 0 0 {steal} {guest} 0\ncpu0 1 2 3 4 5 6 7 8 9 10\n")
    return p


def test_steal_is_the_stolen_share_of_all_cpu_time_between_two_readings(tmp_path):
    a = cpu_times(_stat(tmp_path, "a", user=100, idle=500, steal=40))
    # 300 ticks later: 150 user, 60 stolen, 90 idle; guest time (inside user) is not counted twice
    b = cpu_times(_stat(tmp_path, "b", user=250, idle=590, steal=100, guest=70))
    assert a == CpuTimes(total=650, steal=40)
    share = steal_share(a, b)
    assert abs(share - 60 / 300) < 1e-12
    assert steal_note(share) == "steal 20 %"


def test_unknown_steal_stays_unknown(tmp_path):
    missing = cpu_times(tmp_path / "nope")
    garbled = tmp_path / "g"
    garbled.write_text("intr 1 2 3\n")
    assert missing is None and cpu_times(garbled) is None
    a = CpuTimes(100, 5)
    assert steal_share(None, a) is None and steal_share(a, a) is None  # no time passed
    assert steal_note(None) == "steal unknown"
