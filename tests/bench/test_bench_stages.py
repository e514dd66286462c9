"""The stages benchmark times the shipped pipeline with its sinks on pre-rendered frames."""

from __future__ import annotations

import pytest

from app.config import load_app_config
from app.errors import ConfigError
from bench import stages


def test_stage_benchmark_measures_every_stage():
    cfg = load_app_config()
    r = stages.bench_size(cfg, 160, 128, frames=8, scenario="S1", modality="rgb", warmup=2)
    assert r["size"] == "160x128" and r["frames"] == 8
    st = r["stages_ms"]
    assert set(st) == set(stages.STAGE_KEYS)
    for k in stages.STAGE_KEYS:
        assert st[k]["n"] == 8 and 0 <= st[k]["p50"] <= st[k]["p99"]
    # Ego-motion runs beside the detector by default: the total is the longer of the two plus the
    # stages after them, and at most the sum of all; a frame is the total plus the sink hand-off.
    parts = sum(st[k]["mean"] for k in ("egomotion", "detect", "track", "classify", "geometry"))
    after = sum(st[k]["mean"] for k in ("track", "classify", "geometry"))
    longer = max(st["egomotion"]["mean"], st["detect"]["mean"])
    assert longer + after - 0.05 <= st["total"]["mean"] <= parts * 1.05 + 0.05
    assert st["frame"]["mean"] == pytest.approx(st["total"]["mean"] + st["sinks"]["mean"], rel=0.01)
    assert r["fps_median"] == pytest.approx(1000 / st["frame"]["p50"])
    assert r["cpu_ms_per_frame"] > 0
    assert r["cpu_steal"] is None or 0.0 <= r["cpu_steal"] <= 1.0


def test_in_sequence_the_total_is_the_sum_of_the_stages():
    cfg = load_app_config(None, {"runtime": {"overlap_egomotion": False}})
    st = stages.bench_size(cfg, 160, 128, frames=8, scenario="S1", modality="rgb", warmup=2)["stages_ms"]
    parts = sum(st[k]["mean"] for k in ("egomotion", "detect", "track", "classify", "geometry"))
    assert st["total"]["mean"] == pytest.approx(parts, rel=0.05, abs=0.05)


def test_sizes_option_parses_and_names_bad_entries():
    assert stages.parse_sizes("360x360, 640X512") == ((360, 360), (640, 512))
    with pytest.raises(ConfigError, match="'640-512'"):
        stages.parse_sizes("360x360,640-512")


def test_stages_command_times_the_thermal_camera(tmp_path, capsys):
    from app.cli import main

    out = tmp_path / "b"
    args = ["bench", "stages", "--modality", "ir", "--sizes", "96x96", "--frames", "4", "--out", str(out)]
    assert main(args) == 0
    text = capsys.readouterr().out
    assert "sim:M2, ir, 4 timed frames" in text and "| 96x96 |" in text
    assert (out / "stages.json").is_file()


def test_a_latency_verdict_under_heavy_steal_says_the_host_was_busy():
    quiet = {"fps_median": 40.0, "latency_p99_ms": 30.0, "cpu_steal": 0.01}
    busy = {"fps_median": 12.0, "latency_p99_ms": 150.0, "cpu_steal": 0.28}
    assert stages._bar(quiet) == "PASS (>= 30 fps median, p99 <= 50 ms)"
    verdict = stages._bar(busy)
    assert verdict.startswith("FAIL") and "steal 28 %" in verdict and "host was busy" in verdict


def test_a_failed_bar_on_a_cpu_without_int8_dot_products_points_to_the_lighter_config():
    slow = [{"size": "360x360", "fps_median": 18.0, "latency_p99_ms": 80.0, "cpu_steal": 0.01}]
    fast = [{"size": "360x360", "fps_median": 45.0, "latency_p99_ms": 30.0, "cpu_steal": 0.01}]
    hint = stages._slow_cpu_hint(slow, int8_dot=False)
    assert "configs/examples/cpu_without_vnni.yaml" in hint
    assert stages._slow_cpu_hint(slow, int8_dot=True) == ""  # slow for another reason: no advice
    assert stages._slow_cpu_hint(slow, int8_dot=None) == ""  # unknown CPU
    assert stages._slow_cpu_hint(fast, int8_dot=False) == ""


def test_the_company_bar_is_judged_per_profile_at_its_frame_size():
    sim_ok = {"size": "360x360", "fps_median": 85.0, "latency_p99_ms": 22.0}
    sim_slow = {"size": "360x360", "fps_median": 85.0, "latency_p99_ms": 31.0}  # fast, but p99 too long
    real = {"size": "640x512", "fps_median": 31.0, "latency_p99_ms": 48.0}
    (line,) = stages._company_bars([sim_ok, real], "sim", with_company=True)
    assert line.startswith("Bar of the sim profile at 360x360") and "PASS" in line and "with company" in line
    (line,) = stages._company_bars([sim_slow], "sim", with_company=True)
    assert "FAIL" in line
    (line,) = stages._company_bars([sim_ok, real], "real", with_company=False)
    assert "640x512" in line and "PASS" in line and "--co-load 2 --co-load-encoder" in line
    assert stages._company_bars([sim_ok], "real", with_company=True) == []  # no row of its size
