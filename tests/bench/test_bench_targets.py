"""Benchmark plumbing: tables and result files, and the targets benchmark on real tracker/geometry."""

from __future__ import annotations

import json

from app.config import load_app_config
from bench import targets
from bench.common import md_table, write_result


def test_md_table_and_result_files(tmp_path):
    md = md_table(["a", "b"], [[1, 2.345], ["x", None]])
    assert md.splitlines() == ["| a | b |", "|---|---|", "| 1 | 2.35 |", "| x | - |"]
    paths = write_result(tmp_path, "demo", {"value": 3}, md)
    data = json.loads(paths["json"].read_text())
    assert data["value"] == 3 and "CPU" in data["machine"]
    assert paths["markdown"].read_text().startswith(md)


def test_targets_benchmark_tracks_every_target():
    cfg = load_app_config()
    data, md = targets.run(cfg, frames=20, counts=(1, 5))
    by_n = {r["targets"]: r for r in data["results"]}
    # well-separated synthetic targets with 1 px jitter: one confirmed track each
    assert by_n[1]["mean_tracks"] == 1.0
    assert 4.5 <= by_n[5]["mean_tracks"] <= 5.0
    for r in data["results"]:
        st = r["stages_ms"]
        assert st["total"]["n"] == 20
        assert st["total"]["p50"] >= st["track"]["p50"] > 0
        assert r["track_cpu_ms"]["n"] == 20 and r["track_cpu_ms"]["p50"] > 0
    assert "| 5 |" in md
