"""Small helpers for tests and benchmarks of the bridge (loopback ports, synthetic results)."""

from __future__ import annotations

import socket
import threading
import time

import numpy as np

from perception.types import CameraIntrinsics, Frame, FrameResult, Homography, Track, TrackState


class ListBuffer(list):
    """List-backed stand-in for ``AttitudeBuffer``: anything with ``push()`` works as bridge input."""

    def __init__(self) -> None:
        super().__init__()
        self._lock = threading.Lock()

    def push(self, item) -> None:
        with self._lock:
            self.append(item)

    def snapshot(self) -> list:
        with self._lock:
            return list(self)


def free_udp_port() -> int:
    """A UDP port on 127.0.0.1 that was free a moment ago."""
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


def wait_for(pred, timeout: float = 5.0, step: float = 0.01) -> bool:
    """Poll ``pred`` until it is true or ``timeout`` passes."""
    end = time.monotonic() + timeout
    while time.monotonic() < end:
        if pred():
            return True
        time.sleep(step)
    return bool(pred())


def make_track(
    tid: int, box, state: TrackState = TrackState.CONFIRMED, label: str = "drone", score: float = 0.9, **kw
) -> Track:
    """A track with an xyxy pixel box."""
    return Track(track_id=tid, box=np.asarray(box, dtype=float), score=score, state=state, label=label, **kw)


_IMAGES: dict[tuple[int, int], np.ndarray] = {}


def make_result(
    tracks, width: int = 640, height: int = 480, t: float = 0.0, seq: int = 0, total_ms: float = 12.5
) -> FrameResult:
    """A FrameResult around a (shared, black) image of the given size."""
    img = _IMAGES.setdefault((width, height), np.zeros((height, width, 3), np.uint8))
    frame = Frame(
        image=img,
        timestamp=t,
        seq=seq,
        modality="rgb",
        intrinsics=CameraIntrinsics.from_hfov(width, height, 0.6),
    )
    return FrameResult(
        frame=frame,
        tracks=list(tracks),
        detections=[],
        homography=Homography.identity(),
        timings_ms={"total": total_ms},
    )
