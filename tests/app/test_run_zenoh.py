"""``--zenoh``: a run publishes one tracks message per frame, the same layout as tracks.jsonl."""

from __future__ import annotations

import json
import socket
import time

import numpy as np
import zenoh

from app.config import load_app_config
from app.runtime.build import NoClassifier
from app.runtime.pipeline import Pipeline
from app.runtime.session import run_session
from app.sinks.zenoh_config import session_config
from app.sources.base import SourceInfo, SourceItem
from perception.types import CameraIntrinsics, Detection, Frame, Homography, Track, TrackState


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class SlowStart:
    """Frames at camera pace after a pause that lets the ground station's session connect.

    (Zenoh publishes with congestion control DROP: a burst far faster than any camera may be
    thinned on the wire by design, so the stream is paced like a real one.)
    """

    def __init__(self, n: int):
        K = CameraIntrinsics.from_hfov(64, 48, 0.6)  # noqa: N806
        self.info = SourceInfo("frames", "rgb", 30.0, K, live=False, num_frames=n)
        self.warnings: list[str] = []
        self.n = n

    def __iter__(self):
        time.sleep(1.0)
        for i in range(self.n):
            time.sleep(1 / 30)
            yield SourceItem(Frame(np.zeros((48, 64, 3), np.uint8), i / 30, i, "rgb", self.info.intrinsics))

    def close(self):
        pass


class Stages:
    def update(self, *args, **kwargs):  # ego-motion and tracker roles
        if len(args) == 4:  # tracker: dets, H, timestamp, image_size
            return [Track(7, d.box.copy(), d.score, TrackState.CONFIRMED) for d in args[0]]
        return Homography.identity()

    def detect(self, frame):
        return [Detection(np.array([10.0, 10.0, 20.0, 16.0]), 0.8)]

    def annotate(self, track, *args):
        return track


def test_zenoh_run_publishes_every_frame(tmp_path):
    port = free_port()
    got: list[dict] = []
    ground = zenoh.open(session_config("peer", [f"tcp/127.0.0.1:{port}"], [], False))
    try:
        ground.declare_subscriber(
            "eyeinsky/uav1/tracks", lambda s: got.append(json.loads(s.payload.to_bytes()))
        )
        cfg = load_app_config(
            overrides={
                "zenoh": {"enabled": True, "required": True, "listen": [f"tcp/127.0.0.1:{port}"]},
                "runtime": {"progress": False},
                "outputs": {"video": False},
            }
        )
        st = Stages()
        summary = run_session(
            cfg, tmp_path / "run", pipeline=Pipeline(st, st, st, NoClassifier(), st), source=SlowStart(30)
        )
        deadline = time.monotonic() + 3
        while len(got) < 30 and time.monotonic() < deadline:
            time.sleep(0.05)
    finally:
        ground.close()
    assert summary["frames"] == 30 and summary["frames_dropped"]["sinks"]["zenoh"] == 0
    assert [m["frame"] for m in got] == list(range(30))
    lines = [json.loads(x) for x in (tmp_path / "run" / "tracks.jsonl").read_text().splitlines()]
    assert [m["tracks"] for m in got] == [line["tracks"] for line in lines]
    assert got[0]["tracks"][0]["id"] == 7
