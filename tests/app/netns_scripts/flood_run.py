"""A live run with MAVLink attitude while a second process floods the link port with garbage UDP.

argv: OUT_DIR FLOOD_S. Prints the summary's ``warnings``, ``cues_used`` and ``mavlink`` as JSON.
The flood is bounded: FLOOD_S seconds, loopback, from a child process.
"""

from __future__ import annotations

import contextlib
import json
import multiprocessing as mp
import os
import sys
import time
from pathlib import Path

import numpy as np

from app.config import load_app_config
from app.runtime.pipeline import Pipeline
from app.runtime.session import run_session
from app.sources.base import SourceInfo, SourceItem
from mavlink_bridge.testing import free_udp_port
from perception.types import CameraIntrinsics, Frame, Homography
from sim_fixtures.fake_autopilot import FakeAutopilot, synthetic_telemetry


def flood(port: int, seconds: float) -> None:
    import socket

    rng = np.random.default_rng(1)
    junk = [rng.integers(0, 256, int(n), dtype=np.uint8).tobytes() for n in rng.integers(8, 280, 256)]
    # A 0xFD start byte makes the parser wait for a whole frame: the worst kind of garbage.
    junk = [b"\xfd" + j for j in junk]
    s = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    end = time.monotonic() + seconds
    i = 0
    while time.monotonic() < end:
        with contextlib.suppress(OSError):  # ENOBUFS now and then: the flood goes on
            s.sendto(junk[i & 255], ("127.0.0.1", port))
        i += 1


class Live:
    def __init__(self, seconds: float):
        self.info = SourceInfo("live", "rgb", 30.0, CameraIntrinsics.from_hfov(64, 48, 0.6), live=True)
        self.warnings: list[str] = []
        self.seconds = seconds

    def __iter__(self):
        end = time.monotonic() + self.seconds
        i = 0
        while time.monotonic() < end:
            time.sleep(1 / 30)
            img = np.zeros((48, 64, 3), np.uint8)
            yield SourceItem(Frame(img, time.monotonic(), i, "rgb", self.info.intrinsics))
            i += 1

    def close(self):
        pass


class Ego:
    def update(self, frame, attitude, exclude_boxes=None):
        return Homography.identity()


class Nothing:
    def detect(self, frame):
        return []

    def update(self, *args, **kwargs):
        return []

    def annotate(self, track, *args):
        return track


def main() -> None:
    out, seconds = Path(sys.argv[1]), float(sys.argv[2])
    port = free_udp_port()
    cfg = load_app_config(
        overrides={
            "mavlink": {"url": f"udpin:127.0.0.1:{port}", "system_id": 1},
            "runtime": {"progress": False},
            "outputs": {"video": False},
        }
    )
    nothing = Nothing()
    with FakeAutopilot(f"udpout:127.0.0.1:{port}", synthetic_telemetry(60.0)):
        time.sleep(1.0)
        ctx = mp.get_context("fork")
        procs = [ctx.Process(target=flood, args=(port, seconds), daemon=True) for _ in range(2)]
        for p in procs:
            p.start()
        pipeline = Pipeline(Ego(), nothing, nothing, nothing, nothing)
        summary = run_session(cfg, out / "run", pipeline=pipeline, source=Live(seconds))
        for p in procs:
            p.join(5.0)
    print(json.dumps({k: summary.get(k) for k in ("warnings", "cues_used", "mavlink", "frames")}))
    os._exit(0)


if __name__ == "__main__":
    main()
