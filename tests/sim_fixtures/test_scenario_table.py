"""Scenarios are data: a user adds one in YAML, with no code, and a bad entry names its key."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from common.errors import ConfigError
from sim_fixtures.scenario_table import ENV_EXTRA, evaluate, load_table

ROOT = Path(__file__).resolve().parents[2]

USER_SCENARIO = """
U1:
  description: A user's scenario, a drone and a bird over a static camera
  row: {drones: 1, cam_alt_m: 40, max_dist_m: 30, min_dist_m: 10, max_alt_diff_m: 3}
  duration_s: 2
  camera: {motion: static}
  targets:
    - {class: drone, id: 1, path: {kind: polar, r_min: min_dist_m, r_max: max_dist_m / 2}}
    - {class: bird, id: 10, path: {kind: polar, bearing_half: bearing_half * 0.5, r_min: 8, r_max: 12}}
  occluders:
    - {kind: trees, count: 5, r_min: 80, r_max: 120, spread: 0.5, h_min: 6, h_max: 9}
"""


def test_a_scenario_added_in_yaml_is_listed_and_renders(tmp_path: Path) -> None:
    extra = tmp_path / "mine.yaml"
    extra.write_text(USER_SCENARIO)
    env = {**os.environ, ENV_EXTRA: str(extra), "PYTHONPATH": str(ROOT)}
    listed = subprocess.run(
        [sys.executable, "-m", "app.cli", "sim", "list"], env=env, capture_output=True, text=True, cwd=ROOT
    )
    assert listed.returncode == 0, listed.stderr
    line = next(ln for ln in listed.stdout.splitlines() if ln.startswith("U1 "))
    assert "extra" in line and "1 drone, 1 bird" in line and "A user's scenario" in line
    code = (
        "from sim_fixtures.scenario import get_scenario\n"
        "sc = get_scenario('u1', seed=2, width=96, height=72)\n"
        "f = sc.render_frame(10)\n"
        "print(sc.num_frames, sorted((g.track_id, g.class_name) for g in f.gt))\n"
    )
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, cwd=ROOT)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split(None, 1)[0] == "60"  # 2 s at 30 fps
    assert "(1, 'drone')" in out.stdout  # the drone is in view (the bird may hide behind it)


def test_a_bad_entry_names_the_scenario_and_the_key(tmp_path: Path) -> None:
    bad = tmp_path / "bad.yaml"
    bad.write_text(USER_SCENARIO.replace("r_min: 8,", "r_minimum: 8,"))
    with pytest.raises(ConfigError, match=r"bad\.yaml: U1: targets\.1\.path"):
        load_table([bad])
    bad.write_text(USER_SCENARIO.replace("motion: static", "motion: orbit"))
    with pytest.raises(ConfigError, match=r"U1: camera\.motion"):
        load_table([bad])
    bad.write_text(USER_SCENARIO.replace("max_dist_m / 2", "max_distance / 2"))
    with pytest.raises(ConfigError, match=r"U1: targets\.0\.path\.r_max: .*unknown name 'max_distance'"):
        load_table([bad])


def test_the_shipped_table_is_the_suite() -> None:
    table = load_table([])
    assert [n for n, e in table.items() if e.suite == "accuracy"][:3] == ["S1", "S2", "S3"]
    assert {e.thesis for e in table.values() if e.thesis} == {f"table 3.3 {n}" for n in table if n[0] in "SM"}
    assert all(e.description and e.targets for e in table.values())


def test_expressions_are_arithmetic_only() -> None:
    names = {"min_dist_m": 6.0, "cam_alt_m": 15}
    assert evaluate("min_dist_m + 2", names) == 8.0
    assert evaluate("min(15.0, 0.7 * cam_alt_m)", names) == min(15.0, 0.7 * 15)
    assert evaluate(-3, names) == -3
    for text in ("__import__('os')", "cam_alt_m ** 2", "height_m", "1 +"):
        with pytest.raises(ValueError):
            evaluate(text, names)
