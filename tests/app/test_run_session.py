"""The run loop end to end on synthetic videos with small stand-in stages (fast, no models).

The shipped stages are exercised by test_run_sim.py; here the stages are trivial so the tests
pin down what the runtime itself guarantees: outputs, interruption, bad input.
"""

from __future__ import annotations

import json
import os
import signal
from pathlib import Path

import cv2
import numpy as np
import pytest

from app.config import load_app_config
from app.runtime.pipeline import Pipeline
from app.runtime.session import run_session
from app.sources.base import SourceInfo, SourceItem
from app.sources.memory import MemorySource
from perception.types import (
    Attitude,
    CameraIntrinsics,
    Detection,
    Frame,
    Homography,
    Track,
    TrackState,
)


class FakeEgo:
    def update(self, frame, attitude, exclude_boxes=None):
        return Homography(np.eye(3), "imu" if attitude is not None else "identity", 0.0)


class BlobDetector:
    """Boxes around bright blobs."""

    def detect(self, frame):
        grey = cv2.cvtColor(frame.image, cv2.COLOR_BGR2GRAY)
        n, _, st, _ = cv2.connectedComponentsWithStats((grey > 128).astype(np.uint8))
        return [Detection(np.array([x, y, x + w, y + h], float), 0.9) for x, y, w, h, _ in st[1:n]]


class NearestTracker:
    """One confirmed track per detection, id kept by nearest centre."""

    def __init__(self):
        self.prev: list[Track] = []
        self.next_id = 1

    def update(self, dets, H, timestamp, image_size=None):  # noqa: N803
        out = []
        for d in dets:
            c = np.array(d.center)
            best = min(self.prev, key=lambda t: np.linalg.norm(np.array(t.center) - c), default=None)
            if best is not None and np.linalg.norm(np.array(best.center) - c) < 20:
                tid = best.track_id
            else:
                tid, self.next_id = self.next_id, self.next_id + 1
            out.append(Track(tid, d.box.copy(), d.score, TrackState.CONFIRMED, hits=3))
        self.prev = out
        return out


class FixedLabel:
    def update(self, frame, tracks):
        for t in tracks:
            t.label, t.label_confidence = "drone", 0.8
        return list(tracks)


class NoGeometry:
    def annotate(self, track, frame, attitude, position):
        return track


def fake_pipeline() -> Pipeline:
    return Pipeline(FakeEgo(), BlobDetector(), NearestTracker(), FixedLabel(), NoGeometry())


def write_video(path: Path, n: int, size=(96, 72), resize_at: int | None = None, new_size=(128, 96)) -> Path:
    """MJPG AVI with a white square moving right; from ``resize_at`` on, frames are ``new_size``."""
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"MJPG"), 30, size)
    assert w.isOpened()
    for i in range(n):
        img = np.zeros((size[1], size[0], 3), np.uint8)
        x = 5 + i % (size[0] - 20)
        cv2.rectangle(img, (x, 20), (x + 8, 28), (255, 255, 255), -1)
        w.write(img)
    w.release()
    return path


def config_for(spec: str, **runtime):
    return load_app_config(overrides={"source": {"spec": spec}, "runtime": {"progress": False, **runtime}})


def check_outputs(out: Path, frames: int) -> None:
    """Every output exists, is complete and agrees on the frame count."""
    lines = (out / "tracks.jsonl").read_text().splitlines()
    assert len(lines) == frames
    rows = [json.loads(line) for line in lines]
    assert [r["frame"] for r in rows] == list(range(frames))
    mot = np.loadtxt(out / "mot.txt", delimiter=",", usecols=range(10), ndmin=2)
    assert mot.shape[1] == 10 and mot[:, 0].min() >= 1 and mot[:, 0].max() <= frames
    assert set(np.unique(mot[:, 7:10])) == {-1}
    labels = {line.rsplit(",", 1)[1] for line in (out / "mot.txt").read_text().splitlines()}
    assert labels == {"drone"}
    cap = cv2.VideoCapture(str(out / "annotated.mp4"))
    assert cap.isOpened()
    n = 0
    while cap.read()[0]:
        n += 1
    assert n == frames
    assert not list(out.glob(".*part*"))  # no temporary file left behind
    summary = json.loads((out / "summary.json").read_text())
    assert summary["frames"] == frames


def test_video_run_writes_every_output(tmp_path):
    video = write_video(tmp_path / "in.avi", 40)
    out = tmp_path / "run"
    summary = run_session(config_for(str(video)), out, pipeline=fake_pipeline())
    check_outputs(out, 40)
    lat = summary["latency_ms"]
    assert {"egomotion", "detect", "track", "classify", "geometry", "total"} <= set(lat)
    assert lat["total"]["p99"] >= lat["total"]["p50"] > 0
    assert summary["cues_used"] == {"identity": 40}
    assert summary["frames_without_attitude"] == 40
    # the square is found and keeps one id across the clip
    ids = {
        t["id"]
        for line in (out / "tracks.jsonl").read_text().splitlines()
        for t in json.loads(line)["tracks"]
    }
    assert ids == {1}


def test_a_sink_that_keeps_failing_is_named_in_the_summary(tmp_path):
    from app.sinks.async_sink import AsyncSink

    class Broken:
        name = "uplink"

        def open(self, ctx):
            pass

        def write(self, result):
            raise OSError("link down")

        def close(self):
            pass

    video = write_video(tmp_path / "in.avi", 12)
    sink = AsyncSink(Broken(), maxsize=4, policy="block")
    summary = run_session(
        config_for(str(video)), tmp_path / "run", pipeline=fake_pipeline(), extra_sinks=[sink]
    )
    assert summary["frames"] == 12
    assert "sink uplink: write failed (OSError: link down); 11 more failures" in summary["warnings"]
    check_outputs(tmp_path / "run", 12)  # the other sinks' files are whole


@pytest.mark.parametrize(
    ("steal_after", "share", "warning"),
    [(400, 0.3, "took 30 % of this machine's CPU time"), (110, 0.01, None)],
    ids=["busy host", "quiet host"],
)
def test_a_run_reports_the_cpu_time_its_host_stole(tmp_path, monkeypatch, steal_after, share, warning):
    import app.runtime.session as session
    from app.runtime.cpu_steal import CpuTimes

    readings = iter([CpuTimes(total=10_000, steal=100), CpuTimes(total=11_000, steal=steal_after)])
    monkeypatch.setattr(session, "cpu_times", lambda: next(readings))
    video = write_video(tmp_path / "in.avi", 12)
    summary = run_session(config_for(str(video)), tmp_path / "run", pipeline=fake_pipeline())
    assert summary["cpu_steal"] == share
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["cpu_steal"] == share
    if warning is None:  # under 5 %: no warning
        assert not any("CPU steal" in w for w in summary["warnings"])
    else:
        assert any(warning in w for w in summary["warnings"])


def test_sigint_mid_run_leaves_complete_files(tmp_path):
    video = write_video(tmp_path / "in.avi", 200)

    class Interrupter:
        name = "interrupter"
        n = 0

        def open(self, ctx):
            pass

        def write(self, result):
            self.n += 1
            if self.n == 15:
                os.kill(os.getpid(), signal.SIGINT)

        def close(self):
            pass

    out = tmp_path / "run"
    # A background job (``cmd &`` in a script) starts with SIGINT ignored; the run must install its own
    # handler either way and give back whichever one it found.
    before = signal.getsignal(signal.SIGINT)
    summary = run_session(config_for(str(video)), out, pipeline=fake_pipeline(), extra_sinks=[Interrupter()])
    assert summary["stopped_by"] == "SIGINT"
    assert 15 <= summary["frames"] < 200
    check_outputs(out, summary["frames"])
    assert signal.getsignal(signal.SIGINT) is before


def test_truncated_video_reports_and_keeps_partial_outputs(tmp_path):
    full = write_video(tmp_path / "full.avi", 60)
    data = full.read_bytes()
    cut = tmp_path / "cut.avi"
    cut.write_bytes(data[: len(data) // 2])
    out = tmp_path / "run"
    summary = run_session(config_for(str(cut)), out, pipeline=fake_pipeline())
    assert 0 < summary["frames"] < 60
    assert any("truncated" in w and "of 60 frames" in w for w in summary["warnings"])
    check_outputs(out, summary["frames"])


def test_undecodable_file_is_one_clear_error(tmp_path):
    from app.errors import InputError

    bad = tmp_path / "notavideo.mp4"
    bad.write_bytes(b"\x00" * 1000)
    with pytest.raises(InputError, match="notavideo.mp4: cannot decode"):
        run_session(config_for(str(bad)), tmp_path / "run", pipeline=fake_pipeline())
    assert not (tmp_path / "run").exists()


def test_a_video_cut_before_its_index_says_what_ffmpeg_found(tmp_path, capfd):
    from app.errors import InputError

    full = write_video(tmp_path / "full.mp4", 30)
    cut = tmp_path / "cut.mp4"  # an MP4 writes its index (the moov atom) last
    cut.write_bytes(full.read_bytes()[: full.stat().st_size // 2])
    capfd.readouterr()
    with pytest.raises(InputError) as err:
        run_session(config_for(str(cut)), tmp_path / "run", pipeline=fake_pipeline())
    msg = str(err.value)
    assert msg.count("\n") == 0
    assert "cut.mp4: cannot decode any frame" in msg and "FFmpeg: moov atom not found" in msg
    # FFmpeg's raw line no longer reaches the terminal above the error.
    assert "moov atom" not in capfd.readouterr().err


def test_an_output_directory_that_cannot_be_made_is_one_clear_error(tmp_path):
    from app.errors import InputError

    video = write_video(tmp_path / "in.avi", 5)
    blocker = tmp_path / "afile"
    blocker.write_text("not a directory")
    with pytest.raises(InputError, match="afile: cannot write the output directory"):
        run_session(config_for(str(video)), blocker, pipeline=fake_pipeline())
    with pytest.raises(InputError, match="cannot write the output directory"):
        run_session(config_for(str(video)), blocker / "under", pipeline=fake_pipeline())
    assert blocker.read_text() == "not a directory"


def list_source(images, timestamps, attitudes=None) -> MemorySource:
    """Frames given as a list, with optional attitude per frame."""
    K = CameraIntrinsics.from_hfov(images[0].shape[1], images[0].shape[0], 0.6)  # noqa: N806
    items = [
        SourceItem(Frame(im, t, i, "rgb", K), attitude=(attitudes[i] if attitudes else None))
        for i, (im, t) in enumerate(zip(images, timestamps, strict=True))
    ]
    return MemorySource(items, SourceInfo("list", "rgb", 30.0, K, live=False, num_frames=len(images)))


def test_a_source_with_no_frame_says_so_in_the_summary(tmp_path):
    K = CameraIntrinsics.from_hfov(64, 48, 0.6)  # noqa: N806
    empty = MemorySource([], SourceInfo("empty", "rgb", 30.0, K, live=False, num_frames=0))
    summary = run_session(config_for("unused.avi"), tmp_path / "run", pipeline=fake_pipeline(), source=empty)
    assert summary["frames"] == 0 and "the source delivered no frame" in summary["warnings"]
    assert json.loads((tmp_path / "run" / "summary.json").read_text())["frames"] == 0


def square(w, h, x):
    img = np.zeros((h, w, 3), np.uint8)
    cv2.rectangle(img, (x, h // 3), (x + 8, h // 3 + 8), (255, 255, 255), -1)
    return img


def test_frame_size_change_mid_stream_is_resized(tmp_path):
    images = [square(96, 72, 10 + i) for i in range(10)] + [square(160, 120, 20 + i) for i in range(10)]
    src = list_source(images, [i / 30 for i in range(20)])
    out = tmp_path / "run"
    summary = run_session(config_for("unused.avi"), out, pipeline=fake_pipeline(), source=src)
    check_outputs(out, 20)
    assert any("size changed from 96x72 to 160x120" in w for w in summary["warnings"])
    rows = [json.loads(x) for x in (out / "tracks.jsonl").read_text().splitlines()]
    assert {(r["width"], r["height"]) for r in rows} == {(96, 72)}


def test_backwards_timestamps_and_bad_attitude_do_not_reach_the_stages(tmp_path):
    seen: list[tuple[float, Attitude | None]] = []

    class Recorder(FakeEgo):
        def update(self, frame, attitude, exclude_boxes=None):
            seen.append((frame.timestamp, attitude))
            return super().update(frame, attitude)

    ts = [0.0, 1 / 30, 2 / 30, 1 / 30, float("nan"), 5 / 30]
    good = Attitude(0.0, 0.01, 0.02, 0.5)
    atts = [
        good,
        Attitude(0.0, float("nan"), 0, 0),
        Attitude(0.0, 0.0, 3.0, 0.0),
        Attitude(0.0, 0, 0, 0, rollspeed=1e6),
        good,
        good,
    ]
    src = list_source([square(96, 72, 10 + i) for i in range(6)], ts, atts)
    p = fake_pipeline()
    p.egomotion = Recorder()
    summary = run_session(config_for("unused.avi"), tmp_path / "run", pipeline=p, source=src)
    times = [t for t, _ in seen]
    assert all(b > a for a, b in zip(times, times[1:], strict=False))
    assert [a is not None for _, a in seen] == [True, False, False, False, True, True]
    assert summary["attitude_rejected"] == 3
    assert any("timestamp" in w for w in summary["warnings"])
    assert any("attitude rejected" in w for w in summary["warnings"])


def test_a_failing_frame_is_skipped_and_a_failing_stage_ends_the_run(tmp_path):
    class Flaky(BlobDetector):
        def __init__(self, bad):
            self.bad, self.n = bad, 0

        def detect(self, frame):
            self.n += 1
            if self.bad(self.n):
                raise RuntimeError("boom")
            return super().detect(frame)

    video = write_video(tmp_path / "in.avi", 30)
    p = fake_pipeline()
    p.detector = Flaky(lambda n: n == 7)
    out = tmp_path / "run"
    summary = run_session(config_for(str(video)), out, pipeline=p)
    assert summary["frames"] == 29 and summary["frames_failed"] == 1
    assert any("frame 6: pipeline failed (RuntimeError: boom)" in w for w in summary["warnings"])
    assert len((out / "tracks.jsonl").read_text().splitlines()) == 29

    p = fake_pipeline()
    p.detector = Flaky(lambda n: n > 5)
    out2 = tmp_path / "run2"
    summary = run_session(config_for(str(video)), out2, pipeline=p)
    assert summary["stopped_by"] == "pipeline_failed" and summary["frames_failed"] == 10
    assert summary["error"].startswith("stopped after 10 failed frames in a row, last at frame 14")
    assert "RuntimeError: boom" in summary["error"]
    # outputs are finalised and the summary written, saying why the run ended
    assert len((out2 / "tracks.jsonl").read_text().splitlines()) == 5
    assert json.loads((out2 / "summary.json").read_text())["error"] == summary["error"]
    cap = cv2.VideoCapture(str(out2 / "annotated.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 5


def test_video_with_ground_truth_beside_it_is_scored(tmp_path):
    (tmp_path / "clip" / "gt").mkdir(parents=True)
    video = write_video(tmp_path / "clip" / "rgb.avi", 40)
    # the square drawn by write_video: x = 5 + i, y 20..28 (cv2.rectangle includes both ends: 9 px)
    rows = [f"{i + 1},1,{5 + i},20,9,9,1,1,1\n" for i in range(40)]
    (tmp_path / "clip" / "gt" / "gt.txt").write_text("".join(rows))
    summary = run_session(config_for(str(video)), tmp_path / "run", pipeline=fake_pipeline())
    ev = summary["evaluation"]
    assert ev["GT_IDs"] == 1 and ev["IDs"] == 1 and ev["IDSW"] == 0
    assert ev["HOTA"] > 80  # the blob detector finds the square's exact extent (JPEG edges aside)


def test_live_source_slower_pipeline_drops_and_reports(tmp_path):
    import time

    from app.sources.live_source import LiveSource

    class FastCamera:  # 200 frames at ~500 fps, then unplugged
        n = 0

        def isOpened(self):  # noqa: N802
            return True

        def read(self):
            time.sleep(0.002)
            if self.n >= 200:
                return False, None
            self.n += 1
            return True, square(96, 72, 10 + self.n % 60)

        def get(self, prop):
            return 0.0

        def release(self):
            pass

    class SlowDetector(BlobDetector):
        def detect(self, frame):
            time.sleep(0.01)
            return super().detect(frame)

    src = LiveSource("fakecam", capture_factory=lambda s: FastCamera(), read_timeout_s=0.2)
    p = fake_pipeline()
    p.detector = SlowDetector()
    out = tmp_path / "run"
    summary = run_session(config_for("fakecam"), out, pipeline=p, source=src)
    n = summary["frames"]
    assert n + summary["frames_dropped"]["source"] == 200 and summary["frames_dropped"]["source"] > 50
    assert any("fakecam" in w and "lost" in w for w in summary["warnings"])
    rows = [json.loads(x) for x in (out / "tracks.jsonl").read_text().splitlines()]
    assert len(rows) == n and [r["frame"] for r in rows] == sorted(r["frame"] for r in rows)
    assert "capture_to_output" in summary["latency_ms"]
