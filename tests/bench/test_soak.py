"""``python -m bench.soak``: the whole app live-like with MAVLink, Zenoh and video; RSS and fps tables.

The default run keeps a 9-s soak (the suite's time budget has no room for 60 s); the 60-s one is
``-m slow``.
"""

from __future__ import annotations

import json

import pytest

from bench.soak import main, rss_report


def _soak(tmp_path, capsys, minutes: float) -> dict:
    assert main(["--minutes", str(minutes), "--fps", "10", "--sample-s", "0.5", "--out", str(tmp_path)]) == 0
    text = capsys.readouterr().out
    assert "RSS start MB" in text and "slope MB/min" in text and "p99 ms" in text
    report = json.loads((tmp_path / "soak.json").read_text())
    rss = report["rss"]
    assert 0 < rss["start_mb"] <= rss["peak_mb"] and rss["end_mb"] <= rss["peak_mb"]
    assert report["frames"] > 5 and sum(m["frames"] for m in report["per_minute"]) == report["frames"]
    assert report["mavlink"]["rx"]["ok"] > 50 and report["mavlink"]["link_ups"] == 1
    assert report["sink_dropped"]["zenoh"] >= 0 and (tmp_path / "soak.md").is_file()
    return report


def test_short_soak_prints_rss_fps_and_drops(tmp_path, capsys):
    _soak(tmp_path, capsys, 0.15)


@pytest.mark.slow
def test_60s_soak_rss_growth_after_warmup_is_small(tmp_path, capsys):
    r = _soak(tmp_path, capsys, 1.0)
    assert r["rss"]["growth_after_warmup_pct"] < 5.0


def test_rss_report_slope_and_growth():
    s = [(float(t), int((100 + 0.5 * t / 60) * 2**20)) for t in range(0, 600, 5)]
    r = rss_report(s, warmup_s=60.0)
    assert r["start_mb"] == 100.0 and abs(r["slope_mb_per_min"] - 0.5) < 1e-3
    assert 3.5 < r["growth_after_warmup_pct"] < 4.5
