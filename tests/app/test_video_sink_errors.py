"""Video outputs that cannot be written fail loudly, name the right key, and reach the run summary."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
import pytest

from app.config import load_app_config
from app.errors import ConfigError
from app.runtime.build import sink_errors
from app.sinks.async_sink import AsyncSink
from app.sinks.base import RunContext
from app.sinks.video_sink import VideoSink
from perception.types import CameraIntrinsics, Frame, FrameResult, Homography

K = CameraIntrinsics.from_hfov(64, 48, 0.6)


def ctx(out: Path) -> RunContext:
    return RunContext(out_dir=out, modality="rgb", intrinsics=K, fps=30.0)


def result(seq: int) -> FrameResult:
    frame = Frame(np.zeros((48, 64, 3), np.uint8), seq / 30, seq, "rgb", K)
    return FrameResult(frame, [], [], Homography.identity(), timings_ms={"total": 1.0})


def files_under(d: Path) -> list[str]:
    return sorted(str(p.relative_to(d)) for p in d.rglob("*") if p.is_file())


def test_unknown_codec_fails_at_open_naming_the_fourcc_and_leaves_nothing(tmp_path):
    with pytest.raises(ConfigError, match=r"outputs\.video_fourcc: .*'ZZZZ'.*\.mp4"):
        VideoSink("annotated.mp4", "ZZZZ").open(ctx(tmp_path))
    assert files_under(tmp_path) == []


def test_codec_the_container_cannot_hold_blames_the_fourcc(tmp_path):
    VideoSink("ok.avi", "MJPG").open(ctx(tmp_path))  # the same codec in a container that takes it
    with pytest.raises(ConfigError, match=r"outputs\.video_fourcc: .*'MJPG'.*\.m4v"):
        VideoSink("x.m4v", "MJPG").open(ctx(tmp_path))


def test_a_name_that_is_no_video_blames_the_name_not_the_fourcc(tmp_path):
    with pytest.raises(ConfigError, match=r"^outputs\.video_name: not a video file name") as err:
        VideoSink("x.txt", "mp4v").open(ctx(tmp_path))
    assert "video_fourcc" not in str(err.value)


@pytest.mark.parametrize(
    ("outputs", "key", "why"),
    [
        ({"video_name": "x.txt"}, "outputs.video_name", "not a video file name"),
        ({"video_name": "/tmp/x.mp4"}, "outputs.video_name", "inside the run directory"),
        ({"video_name": "../x.mp4"}, "outputs.video_name", "inside the run directory"),
        ({"video_fourcc": "mp4\u00e9"}, "outputs.video_fourcc", "printable ASCII"),
    ],
)
def test_config_rejects_bad_video_settings_by_key(outputs, key, why):
    with pytest.raises(ConfigError, match=rf"{key}: .*{why}"):
        load_app_config(overrides={"outputs": outputs})


def test_config_keeps_a_video_name_in_a_subdirectory():
    assert load_app_config(overrides={"outputs": {"video_name": "sub/dir/x.mp4"}}).outputs.video_name == (
        "sub/dir/x.mp4"
    )


def test_video_in_a_subdirectory_is_created_and_complete(tmp_path):
    sink = VideoSink("sub/dir/x.mp4")
    sink.open(ctx(tmp_path))
    for i in range(5):
        sink.write(result(i))
    sink.close()
    assert files_under(tmp_path) == ["sub/dir/x.mp4"]  # no hidden .x.part.mp4 left behind
    cap = cv2.VideoCapture(str(tmp_path / "sub" / "dir" / "x.mp4"))
    n = 0
    while cap.read()[0]:
        n += 1
    assert n == 5


def test_no_frames_means_no_file_and_a_clean_close(tmp_path):
    sink = VideoSink("annotated.mp4")
    sink.open(ctx(tmp_path))
    sink.close()
    assert files_under(tmp_path) == []


class UnopenedWriter:
    """What ``cv2.VideoWriter`` returns when it cannot write a codec at a size."""

    def isOpened(self):  # noqa: N802 - OpenCV's name
        return False

    def release(self):
        pass


def test_writer_failing_at_the_frame_size_is_reported_and_close_does_not_crash(tmp_path, monkeypatch):
    video = VideoSink("annotated.mp4")
    sink = AsyncSink(video, maxsize=8, policy="block")
    sink.open(ctx(tmp_path))  # the probe passes
    monkeypatch.setattr(cv2, "VideoWriter", lambda *args: UnopenedWriter())

    def no_writer(*args):
        raise RuntimeError("encoder refused the size")

    monkeypatch.setattr("app.sinks.video_sink.FragmentedVideoWriter", no_writer)
    for i in range(3):
        sink.write(result(i))
    sink.close()  # was: FileNotFoundError renaming a temporary file never created
    assert files_under(tmp_path) == [] and video.frames_written == 0
    assert sink.errors == 3
    errors = sink_errors([sink])
    assert list(errors) == ["video"]
    assert errors["video"].startswith("write failed (ConfigError: outputs.video_fourcc:")
    assert "at 64x48" in errors["video"] and errors["video"].endswith("; 2 more failures")


def test_close_failure_is_recorded_and_still_raised(tmp_path):
    class BadClose(VideoSink):
        def close(self):
            raise OSError("disk gone")

    sink = AsyncSink(BadClose(), maxsize=8)
    sink.open(ctx(tmp_path))
    with pytest.raises(OSError, match="disk gone"):
        sink.close()
    assert sink_errors([sink]) == {"video": "close failed (OSError: disk gone)"}


def test_healthy_sinks_report_no_errors(tmp_path):
    sink = AsyncSink(VideoSink("annotated.mp4"), maxsize=8)
    sink.open(ctx(tmp_path))
    sink.write(result(0))
    sink.close()
    assert sink_errors([sink]) == {}
    assert files_under(tmp_path) == ["annotated.mp4"]
