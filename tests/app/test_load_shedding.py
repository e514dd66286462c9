"""Load shedding on a live source: the detector's mirrored pass goes while frames run late, and returns.

The shedder alone on synthetic timings (when it sheds, when it restores, the probe), then a whole run
of a live source whose detector really is too slow with its mirrored pass: the run holds the camera's
rate without it and says so in the summary, while a recorded video with the same detector keeps it.
"""

from __future__ import annotations

import time

import numpy as np

from app.config import load_app_config
from app.runtime.load_shedding import PROBE_EVERY, WARMUP, WINDOW, LoadShedder
from app.runtime.pipeline import Pipeline
from app.runtime.session import run_session
from app.sources.base import SourceInfo, SourceItem
from app.sources.memory import MemorySource
from perception.types import CameraIntrinsics, Detection, Frame
from tests.app.test_run_session import FakeEgo, FixedLabel, NearestTracker, NoGeometry, square

INTERVAL_MS = 1000.0 / 30.0
FRAMES = 150  # of the live run: most of them after the shedding


class FlipDetector:
    """A detector whose mirrored pass costs ``pass_ms`` on top of ``base_ms`` (sleeps: real time)."""

    def __init__(self, base_ms: float, pass_ms: float, flip_tta: bool = True) -> None:
        self.base_ms, self.pass_ms, self.flip_tta = base_ms, pass_ms, flip_tta
        self.passes: list[bool] = []  # whether each frame ran the mirrored pass

    def detect(self, frame):
        self.passes.append(self.flip_tta)
        time.sleep((self.base_ms + (self.pass_ms if self.flip_tta else 0.0)) / 1e3)
        return [Detection(np.array([10.0, 20.0, 18.0, 28.0]), 0.9)]


class Knob:
    flip_tta = True


def feed(
    shedder: LoadShedder, frames: int, frame_on: float, frame_off: float, detect_on: float, detect_off: float
):
    """Frames whose times depend on whether the pass is on, as a real detector's would."""
    for _ in range(frames):
        on = shedder.detector.flip_tta
        shedder.observe({"frame": frame_on if on else frame_off, "detect": detect_on if on else detect_off})


def warmed() -> LoadShedder:
    """A shedder past its warm-up (frames that fitted)."""
    s = LoadShedder(Knob(), INTERVAL_MS)
    feed(s, WARMUP, frame_on=20.0, frame_off=10.0, detect_on=15.0, detect_off=8.0)
    assert s.detector.flip_tta
    return s


def test_a_slow_start_is_not_judged():
    """A model's first runs are slow; the shedder waits them out."""
    s = LoadShedder(Knob(), INTERVAL_MS)
    feed(s, WARMUP, frame_on=90.0, frame_off=90.0, detect_on=80.0, detect_off=80.0)
    feed(s, 100, frame_on=25.0, frame_off=15.0, detect_on=18.0, detect_off=9.0)
    assert s.detector.flip_tta and s.switches_off == 0


def test_frames_that_fit_keep_the_pass():
    s = warmed()
    feed(s, 200, frame_on=30.0, frame_off=18.0, detect_on=24.0, detect_off=12.0)
    assert s.detector.flip_tta and s.frames_shed == 0 and s.switches_off == 0


def test_late_frames_shed_the_pass_after_one_window_and_it_stays_off_while_it_would_not_fit():
    s = warmed()
    feed(s, WINDOW - 1, frame_on=40.0, frame_off=28.0, detect_on=30.0, detect_off=18.0)
    assert s.detector.flip_tta  # one window first: a few slow frames change nothing
    feed(s, 1, frame_on=40.0, frame_off=28.0, detect_on=30.0, detect_off=18.0)
    assert not s.detector.flip_tta and s.switches_off == 1
    # Without it, 28 ms; with it again 28 + 12 ms would not fit the 33 ms interval: it stays off.
    feed(s, PROBE_EVERY - 1, frame_on=40.0, frame_off=28.0, detect_on=30.0, detect_off=18.0)
    assert not s.detector.flip_tta and s.frames_shed == PROBE_EVERY - 1


def test_one_slow_frame_does_not_shed():
    s = warmed()
    for i in range(100):
        s.observe({"frame": 80.0 if i % WINDOW == 3 else 20.0, "detect": 15.0})
    assert s.detector.flip_tta


def test_the_pass_returns_once_the_load_falls():
    s = warmed()
    feed(s, WINDOW, frame_on=45.0, frame_off=30.0, detect_on=30.0, detect_off=15.0)
    assert not s.detector.flip_tta
    # The neighbour stopped: 12 ms without the pass, + its 15 ms measured cost = 27 ms, under 85 % of 33.
    feed(s, WINDOW, frame_on=27.0, frame_off=12.0, detect_on=30.0, detect_off=15.0)
    assert s.detector.flip_tta
    feed(s, 100, frame_on=27.0, frame_off=12.0, detect_on=30.0, detect_off=15.0)
    assert s.detector.flip_tta and s.switches_off == 1


def test_a_stale_cost_is_measured_again_by_a_probe():
    """Its cost was measured under a heavy load; the load fell and the pass is cheap again."""
    s = warmed()
    feed(s, WINDOW, frame_on=70.0, frame_off=30.0, detect_on=60.0, detect_off=15.0)
    assert not s.detector.flip_tta
    feed(s, PROBE_EVERY - 1, frame_on=25.0, frame_off=20.0, detect_on=20.0, detect_off=15.0)
    assert not s.detector.flip_tta  # 20 + the stale 45 ms would not fit
    feed(s, 1, frame_on=25.0, frame_off=20.0, detect_on=20.0, detect_off=15.0)
    assert s.detector.flip_tta  # the probe
    feed(s, 3 * WINDOW, frame_on=25.0, frame_off=20.0, detect_on=20.0, detect_off=15.0)
    assert s.detector.flip_tta and s.switches_off == 1  # 25 ms fits: it stays on


def test_the_interval_held_is_the_cameras_measured_one_not_the_reported_rate():
    """A camera that says 30 fps but delivers 15: a 45 ms frame keeps up with it, nothing is shed."""
    s = LoadShedder(Knob(), INTERVAL_MS)
    for i in range(WARMUP + 100):
        s.observe({"frame": 45.0, "detect": 30.0}, timestamp=i / 15.0)
    assert s.detector.flip_tta and abs(s.interval_ms - 1000 / 15) < 1e-6
    # A gap over which the capture queue dropped two frames is three camera intervals.
    s = LoadShedder(Knob(), 50.0)
    for i in range(2 * WINDOW):
        s.observe({"frame": 20.0, "detect": 10.0}, timestamp=i * 3 / 30.0, dropped=2)
    assert abs(s.interval_ms - INTERVAL_MS) < 1e-6


def test_nothing_to_shed_without_a_configured_pass_or_a_known_rate():
    assert LoadShedder.for_source(FlipDetector(1, 1, flip_tta=False), 30.0) is None
    assert LoadShedder.for_source(object(), 30.0) is None
    assert LoadShedder.for_source(FlipDetector(1, 1), 0.0) is None
    assert LoadShedder.for_source(FlipDetector(1, 1), None) is None
    assert LoadShedder.for_source(FlipDetector(1, 1), 25.0).interval_ms == 40.0


def _source(n: int, live: bool) -> MemorySource:
    K = CameraIntrinsics.from_hfov(96, 72, 0.6)  # noqa: N806
    items = [SourceItem(Frame(square(96, 72, 10 + i % 60), i / 30.0, i, "rgb", K)) for i in range(n)]
    return MemorySource(items, SourceInfo("cam", "rgb", 30.0, K, live=live, num_frames=None if live else n))


class StatusSink:
    """A sink with a status message, as the Zenoh sink has: records what the run adds to it."""

    name = "status"

    def __init__(self) -> None:
        self.sources: dict = {}

    def add_status_source(self, name, fn) -> None:
        self.sources[name] = fn

    def open(self, ctx) -> None:
        pass

    def write(self, result) -> None:
        pass

    def close(self) -> None:
        pass


def _run(tmp_path, live: bool, shed_load: bool = True, status: StatusSink | None = None):
    det = FlipDetector(base_ms=8.0, pass_ms=40.0)  # 48 ms with the pass: a 30 fps camera cannot wait
    pipeline = Pipeline(FakeEgo(), det, NearestTracker(), FixedLabel(), NoGeometry())
    cfg = load_app_config(
        overrides={
            "source": {"spec": "unused.avi"},
            "runtime": {"progress": False, "shed_load": shed_load},
            "stream": {"enabled": False},
            "foxglove": {"mcap": False},
        }
    )
    extra = [status] if status is not None else None
    summary = run_session(
        cfg, tmp_path / "run", pipeline=pipeline, source=_source(FRAMES, live), extra_sinks=extra
    )
    return det, summary


def test_a_live_camera_too_slow_with_the_pass_runs_without_it_and_says_so(tmp_path):
    status = StatusSink()
    det, summary = _run(tmp_path, live=True, status=status)
    assert status.sources["load_shedding"]() == summary["load_shedding"]  # the status message's part
    judged = WARMUP + WINDOW  # the warm-up, then one window of late frames
    assert det.passes[:judged] == [True] * judged
    assert not any(det.passes[judged:])  # 8 ms without it, +40 would not fit 33 ms: off to the end
    assert summary["load_shedding"] == {
        "interval_ms": 33.33,
        "flip_pass_on": False,
        "frames_without_flip_pass": FRAMES - judged,
        "times_shed": 1,
    }
    off = f"mirrored-frame pass was off for {FRAMES - judged} of {FRAMES} frames"
    assert any(off in w for w in summary["warnings"])
    assert summary["latency_ms"]["detect"]["p50"] < INTERVAL_MS


def test_a_recorded_video_and_a_run_with_shedding_off_keep_the_pass(tmp_path):
    status = StatusSink()
    det, summary = _run(tmp_path / "file", live=False, status=status)
    assert all(det.passes) and "load_shedding" not in summary and not status.sources
    det, summary = _run(tmp_path / "off", live=True, shed_load=False)
    assert all(det.passes) and "load_shedding" not in summary
