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


def free_tcp_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    s = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
    s.bind(("127.0.0.1", 0))
    port = s.getsockname()[1]
    s.close()
    return port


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


def attitude_mapping_errors(received, sent) -> list[float]:
    """Host-time error of each received Attitude against the fake autopilot's ATTITUDE sent nearest in time.

    ``sent`` are ``sim_fixtures.fake_autopilot.SentAttitude`` records. The nearest one (by the host
    time its ``time_boot_ms`` stands for) must carry the same angles (to float32 precision): with
    ATTITUDE every 20 ms, a mapping more than 10 ms off would pick a neighbour and fail here.
    """
    import bisect

    sent = sorted(sent, key=lambda s: s.t_true)
    times = [s.t_true for s in sent]
    errs = []
    for a in received:
        i = bisect.bisect_left(times, a.timestamp)
        cands = [sent[j] for j in (i - 1, i) if 0 <= j < len(sent)]
        if not cands:
            raise AssertionError(f"nothing was sent near {a}")
        s = min(cands, key=lambda c: abs(c.t_true - a.timestamp))
        for k in ("roll", "pitch", "yaw"):
            if abs(getattr(a, k) - getattr(s, k)) > 1e-6:
                raise AssertionError(
                    f"{k} {getattr(a, k)} received at {a.timestamp} but {getattr(s, k)} sent then"
                )
        errs.append(a.timestamp - s.t_true)
    return errs
