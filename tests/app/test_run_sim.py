"""``eyeinsky run`` with the shipped stages on short simulated scenarios (the README's main command)."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import numpy as np
import pytest

from app.config import REPO_ROOT, load_app_config
from app.runtime.session import run_session


def mp4_frames(path: Path) -> int:
    cap = cv2.VideoCapture(str(path))
    assert cap.isOpened(), path
    n = 0
    while cap.read()[0]:
        n += 1
    return n


def assert_complete(out: Path) -> dict:
    summary = json.loads((out / "summary.json").read_text())
    n = summary["frames"]
    rows = [json.loads(x) for x in (out / "tracks.jsonl").read_text().splitlines()]
    assert len(rows) == n and [r["frame"] for r in rows] == list(range(n))
    text = (out / "mot.txt").read_text().strip()
    if text:
        mot = np.loadtxt(out / "mot.txt", delimiter=",", usecols=range(10), ndmin=2)
        assert mot[:, 0].min() >= 1 and mot[:, 0].max() <= n
        assert (mot[:, 4] > 0).all() and (mot[:, 5] > 0).all()
    assert mp4_frames(out / "annotated.mp4") == n
    assert not list(out.glob(".*part*"))
    return summary


def test_sim_run_produces_every_output_and_scores_itself(tmp_path):
    cfg = load_app_config(
        overrides={"source": {"spec": "sim:S1", "sim_duration_s": 1.0}, "runtime": {"progress": False}}
    )
    out = tmp_path / "run"
    summary = run_session(cfg, out)
    assert summary["frames"] == 30
    assert_complete(out)
    assert set(summary["outputs"]) >= {"annotated.mp4", "tracks.jsonl", "mot.txt", "config.json"}
    lat = summary["latency_ms"]
    for stage in ("egomotion", "detect", "track", "classify", "geometry", "total", "frame"):
        assert lat[stage]["n"] == 30 and lat[stage]["p99"] >= lat[stage]["p50"] >= 0
    assert sum(summary["cues_used"].values()) == 30
    assert summary["frames_without_attitude"] == 0  # the simulator supplies attitude with every frame
    ev = summary["evaluation"]
    assert ev is not None and 0.0 <= ev["HOTA"] <= 100.0 and ev["GT_IDs"] >= 1


def _cli(*args: str, cwd: Path = REPO_ROOT) -> subprocess.Popen:
    env = {**os.environ, "OMP_NUM_THREADS": "1"}
    return subprocess.Popen(
        [sys.executable, "-m", "app.cli", "run", *args],
        cwd=cwd,
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )


@pytest.mark.parametrize(("sig", "status"), [(signal.SIGTERM, 0), (signal.SIGINT, 130)])
def test_a_signal_mid_run_leaves_playable_outputs(tmp_path, sig, status):
    out = tmp_path / "run"
    # started outside the repository: the shipped models must still be found
    proc = _cli("--source", "sim:S2", "--duration", "30", "--no-progress", "--out", str(out), cwd=tmp_path)
    jsonl = out / "tracks.jsonl"
    deadline = time.monotonic() + 60
    while time.monotonic() < deadline and proc.poll() is None:
        if jsonl.is_file() and len(jsonl.read_text().splitlines()) >= 10:
            break
        time.sleep(0.1)
    assert proc.poll() is None, proc.communicate()
    proc.send_signal(sig)
    stdout, stderr = proc.communicate(timeout=60)
    # SIGTERM is a clean stop (a service manager's); Ctrl-C reports itself as the shell expects.
    assert proc.returncode == status, stderr
    summary = assert_complete(out)
    assert summary["stopped_by"] == sig.name
    assert 10 <= summary["frames"] < 900
    assert f"stopped by: {sig.name}" in stdout


def test_missing_video_is_one_line_error(tmp_path, capsys):
    from app.cli import main

    assert main(["run", "--source", str(tmp_path / "nope.mp4"), "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("eyeinsky run: error: ") and err.count("\n") == 0
    assert "nope.mp4: no such file" in err
    assert main(["run", "--source", str(tmp_path), "--out", str(tmp_path / "o")]) == 1
    assert "is a directory, not a video file" in capsys.readouterr().err
    assert not (tmp_path / "o").exists()
