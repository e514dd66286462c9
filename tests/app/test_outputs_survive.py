"""Outputs that survive: SIGKILL mid-run, a full disk, a torn line, an existing run directory."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import cv2
import pytest

from app.atomic_write import write_json_atomic
from app.cli import main
from app.sinks.files_sink import truncate_torn_tail
from sim_fixtures.netns import REPO, mountns_available

SCRIPT = Path(__file__).parent / "netns_scripts" / "outputs_run.py"
ENV = {**os.environ, "PYTHONPATH": str(REPO)}


def _decodable(path: Path) -> int:
    cap = cv2.VideoCapture(str(path))
    n = 0
    while cap.read()[0]:
        n += 1
    return n


def test_sigkill_mid_run_leaves_a_playable_video_and_parseable_track_files(tmp_path):
    out = tmp_path / "run"
    p = subprocess.Popen(
        [sys.executable, str(SCRIPT), str(out), "3000", "160", "120", "1"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env=ENV,
        cwd=str(REPO),
    )
    try:
        end = time.monotonic() + 60
        jsonl = out / "tracks.jsonl"
        while time.monotonic() < end:
            if jsonl.is_file() and jsonl.read_bytes().count(b"\n") >= 90:  # 3 s of video
                break
            time.sleep(0.05)
        n_at_kill = jsonl.read_bytes().count(b"\n")
        p.send_signal(signal.SIGKILL)
        p.wait(10)
    finally:
        if p.poll() is None:
            p.kill()
    assert n_at_kill >= 90
    video = out / "annotated.mp4"
    frames = _decodable(video)
    # everything up to the last fragment plays: at most 1 s (30 frames) short of what was written
    assert frames >= n_at_kill - 30, (frames, n_at_kill)
    lines = jsonl.read_text().splitlines()
    assert len(lines) >= n_at_kill and all(json.loads(line)["frame"] >= 0 for line in lines)
    for line in (out / "mot.txt").read_text().splitlines():
        assert len(line.split(",")) == 11


@pytest.mark.skipif(not mountns_available(), reason="needs unshare -rm to mount a small tmpfs")
def test_full_disk_keeps_summary_valid_and_names_the_failed_sink(tmp_path):
    mnt = tmp_path / "small"
    mnt.mkdir()
    # A 1 MB tmpfs mounted in a private mount namespace: ENOSPC for real, nobody else's disk touched.
    cmd = (
        f"mount -t tmpfs -o size=1m tmpfs {mnt} && {sys.executable} {SCRIPT} {mnt}/run 400 640 480 0 && "
        f"cp {mnt}/run/summary.json {mnt}/run/tracks.jsonl {mnt}/run/mot.txt {tmp_path}/"
    )
    r = subprocess.run(
        ["unshare", "-rm", "sh", "-c", cmd],
        capture_output=True,
        text=True,
        env=ENV,
        cwd=str(REPO),
        timeout=120,
    )
    assert r.returncode == 0, r.stderr[-3000:]
    summary = json.loads(r.stdout.strip().splitlines()[-1])
    stopped = summary["sinks_stopped"]
    assert "video" in stopped and stopped["video"]["path"].endswith("annotated.mp4"), stopped
    assert "No space left on device" in stopped["video"]["error"]
    assert any("sink video stopped: No space left on device writing" in w for w in summary["warnings"])
    assert "sink video stopped: No space left on device writing" in r.stderr  # said on stderr too
    assert summary["frames"] == 400  # the pipeline and the sinks that could write went on
    assert json.loads((tmp_path / "summary.json").read_text()) == summary  # on the full disk, whole
    for name in ("tracks.jsonl", "mot.txt"):  # never a torn last line
        data = (tmp_path / name).read_bytes()
        assert not data or data.endswith(b"\n")
    for line in (tmp_path / "tracks.jsonl").read_text().splitlines():
        json.loads(line)


def test_torn_last_line_is_cut_back_to_the_last_newline(tmp_path):
    p = tmp_path / "tracks.jsonl"
    p.write_bytes(b'{"frame":0}\n{"frame":1}\n{"fra')
    assert truncate_torn_tail(p) == 5
    assert p.read_bytes() == b'{"frame":0}\n{"frame":1}\n'
    assert truncate_torn_tail(p) == 0


def test_atomic_json_leaves_old_content_when_the_write_fails(tmp_path, monkeypatch):
    p = tmp_path / "summary.json"
    write_json_atomic(p, {"a": 1})

    def boom(*a, **k):
        raise OSError(28, "No space left on device")

    monkeypatch.setattr(os, "fsync", boom)
    with pytest.raises(OSError):
        write_json_atomic(p, {"a": 2})
    assert json.loads(p.read_text()) == {"a": 1} and [x.name for x in tmp_path.iterdir()] == ["summary.json"]


def test_run_refuses_a_non_empty_out_dir_without_force(tmp_path, capsys):
    out = tmp_path / "old"
    out.mkdir()
    (out / "summary.json").write_text("{}")
    assert main(["run", "--out", str(out), "--no-progress", "--max-frames", "1"]) == 2
    assert "--force" in capsys.readouterr().err
    assert (out / "summary.json").read_text() == "{}"
