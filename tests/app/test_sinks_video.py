"""Annotated video: each shown track gets its box and an ID / class / confidence caption (thesis 1.3.1)."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np

from app.sinks.base import RunContext
from app.sinks.overlay import annotate, track_caption
from app.sinks.video_sink import VideoSink
from perception.types import (
    CameraIntrinsics,
    Frame,
    FrameResult,
    Homography,
    RangeEstimate,
    Track,
    TrackState,
)

K = CameraIntrinsics.from_hfov(320, 240, 0.6)


def result(tracks, seq=0):
    return FrameResult(
        Frame(np.zeros((240, 320, 3), np.uint8), seq / 30, seq, "rgb", K),
        tracks,
        [],
        Homography.identity(),
        timings_ms={"total": 12.5},
    )


def track(tid, box, state=TrackState.CONFIRMED, tsu=0, **kw):
    return Track(tid, np.array(box, float), 0.84, state, time_since_update=tsu, **kw)


def test_caption_has_id_class_and_both_confidences():
    t = track(
        7, [0, 0, 10, 10], label="drone", label_confidence=0.91, range=RangeEstimate(123.4, 20.0, "drone")
    )
    assert track_caption(t) == "#7 drone 0.91 | det 0.84 r=123m"


def test_only_current_confirmed_tracks_are_drawn_unless_tentative_asked():
    shown = track(1, [100, 100, 130, 120], label="bird", label_confidence=0.7)
    tentative = track(2, [200, 150, 230, 170], state=TrackState.TENTATIVE)
    coasting = track(3, [20, 180, 50, 200], tsu=2)
    img = annotate(result([shown, tentative, coasting]))
    assert img[100, 100:131].any() and img[100:121, 130].any()  # box outline of the shown track
    assert not img[150:171, 200:231].any()  # tentative hidden by default
    assert not img[180:201, 20:51].any()  # a track not seen this frame is not drawn as if it were
    img_t = annotate(result([tentative]), draw_tentative=True)
    assert img_t[150, 200:231].any()
    assert img[0:10, 0:100].any()  # status header


def _decodable(path: Path) -> int:
    cap = cv2.VideoCapture(str(path))
    n = 0
    while cap.read()[0]:
        n += 1
    return n


def test_video_file_plays_while_written_and_is_complete_after_close(tmp_path: Path):
    sink = VideoSink("out.mp4")
    sink.open(RunContext(out_dir=tmp_path, modality="rgb", intrinsics=K, fps=30.0))
    for i in range(45):
        sink.write(result([track(1, [10 + i, 10, 30 + i, 20])], seq=i))
    # fragmented MP4: what is on disk now plays (a kill here would keep it), to within 0.5 s
    assert _decodable(tmp_path / "out.mp4") >= 45 - 15
    for i in range(45, 12 + 45):
        sink.write(result([track(1, [10, 10, 30, 20])], seq=i))
    sink.close()
    assert (tmp_path / "out.mp4").is_file() and not list(tmp_path.glob(".*"))
    cap = cv2.VideoCapture(str(tmp_path / "out.mp4"))
    assert _decodable(tmp_path / "out.mp4") == 57 and cap.get(cv2.CAP_PROP_FRAME_WIDTH) == 320
