"""``--mavlink``: a live run gets attitude from the autopilot link and sends its targets back."""

from __future__ import annotations

import time

import numpy as np

from app.config import load_app_config
from app.runtime.pipeline import Pipeline
from app.runtime.session import run_session
from app.sources.base import SourceInfo, SourceItem
from mavlink_bridge.testing import free_udp_port, wait_for
from perception.types import CameraIntrinsics, Detection, Frame, Homography, Track, TrackState
from sim_fixtures.fake_autopilot import FakeAutopilot, synthetic_telemetry


class PacedLive:
    """A live camera stand-in: 30 fps frames with host-monotonic timestamps, after a start-up pause."""

    def __init__(self, n: int, start_delay_s: float = 0.5):
        self.n, self.delay = n, start_delay_s
        K = CameraIntrinsics.from_hfov(96, 72, 0.6)  # noqa: N806
        self.info = SourceInfo("paced", "rgb", 30.0, K, live=True)
        self.warnings: list[str] = []

    def __iter__(self):
        time.sleep(self.delay)  # the link comes up before the first frame, as in flight
        for i in range(self.n):
            time.sleep(1 / 30)
            img = np.zeros((72, 96, 3), np.uint8)
            yield SourceItem(Frame(img, time.monotonic(), i, "rgb", self.info.intrinsics))

    def close(self):
        pass


class SpyEgo:
    def __init__(self):
        self.seen = []

    def update(self, frame, attitude, exclude_boxes=None):
        self.seen.append(attitude)
        return Homography.identity()


class OneTarget:
    def detect(self, frame):
        return [Detection(np.array([40.0, 30.0, 50.0, 36.0]), 0.9)]

    def update(self, dets, H, timestamp, image_size=None):  # noqa: N803 - tracker role
        return [Track(1, d.box.copy(), d.score, TrackState.CONFIRMED, hits=5) for d in dets]


class Passthrough:
    def update(self, frame, tracks):
        return tracks

    def annotate(self, track, frame, attitude, position):
        return track


def test_mavlink_attitude_reaches_the_stages_and_targets_go_out(tmp_path):
    port = free_udp_port()
    ego, one = SpyEgo(), OneTarget()
    pipeline = Pipeline(ego, one, one, Passthrough(), Passthrough())
    cfg = load_app_config(
        overrides={
            "mavlink": {"url": f"udpin:127.0.0.1:{port}", "system_id": 1},
            "runtime": {"progress": False},
            "outputs": {"video": False},
        }
    )
    with FakeAutopilot(f"udpout:127.0.0.1:{port}", synthetic_telemetry(30.0)) as ap:
        summary = run_session(cfg, tmp_path / "run", pipeline=pipeline, source=PacedLive(45))
        got_status = wait_for(lambda: any(k[0] == "CAMERA_TRACKING_IMAGE_STATUS" for k in ap.received), 3.0)
    assert got_status
    assert summary["frames"] == 45
    with_att = [a for a in ego.seen if a is not None]
    assert len(with_att) >= 30  # once samples flow, every frame has attitude
    assert all(abs(a.roll) < 0.06 for a in with_att)  # the synthetic telemetry's roll stays within 0.05 rad
    assert summary["frames_dropped"]["sinks"]["mavlink"] == 0
    lat = summary["latency_ms"]
    assert lat["capture_to_output"]["p50"] >= lat["frame"]["p50"]  # capture age includes the stages
