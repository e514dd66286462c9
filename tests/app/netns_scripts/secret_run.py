"""A run with a signed MAVLink link and Zenoh on, inside its own netns; records what leaves it.

argv: OUT_DIR KEY. Writes OUT_DIR/run/ (the run), OUT_DIR/log.txt (DEBUG log of every logger) and
OUT_DIR/zenoh.json (every Zenoh reply and sample a ground station got).
"""

from __future__ import annotations

import json
import logging
import sys
import threading
import time
from pathlib import Path

import numpy as np
import zenoh
from one_box_stages import OneBoxStages

from app.config import load_app_config
from app.runtime.build import NoClassifier
from app.runtime.pipeline import Pipeline
from app.runtime.session import run_session
from app.sinks.zenoh_config import session_config
from app.sources.base import SourceInfo, SourceItem
from mavlink_bridge.mav import signing_secret
from mavlink_bridge.testing import free_udp_port
from perception.types import CameraIntrinsics, Frame
from sim_fixtures.fake_autopilot import FakeAutopilot


class Live:
    def __init__(self, n: int):
        self.info = SourceInfo("live", "rgb", 30.0, CameraIntrinsics.from_hfov(64, 48, 0.6), live=True)
        self.warnings: list[str] = []
        self.n = n

    def __iter__(self):
        time.sleep(1.0)  # link and ground station connect first
        for i in range(self.n):
            time.sleep(1 / 30)
            yield SourceItem(
                Frame(np.zeros((48, 64, 3), np.uint8), time.monotonic(), i, "rgb", self.info.intrinsics)
            )

    def close(self):
        pass


def main() -> None:
    out, key = Path(sys.argv[1]), sys.argv[2]
    logging.basicConfig(level=logging.DEBUG, filename=out / "log.txt", format="%(name)s %(message)s")
    mav_port, z_port = free_udp_port(), free_udp_port()
    cfg = load_app_config(
        overrides={
            "mavlink": {"url": f"udpin:127.0.0.1:{mav_port}", "signing_key": key},
            "zenoh": {"enabled": True, "required": True, "listen": [f"tcp/127.0.0.1:{z_port}"]},
            "runtime": {"progress": False},
            "outputs": {"video": False},
        }
    )
    logging.getLogger("secret_run").debug("config %r", cfg)  # what a careless log line would show
    ap = FakeAutopilot(f"udpout:127.0.0.1:{mav_port}")
    ap.start()
    ap._conn.setup_signing(signing_secret(key), sign_outgoing=True)
    got: list[str] = []
    stop = threading.Event()

    def ground() -> None:
        time.sleep(0.8)
        s = zenoh.open(session_config("peer", [f"tcp/127.0.0.1:{z_port}"], [], False))
        s.declare_subscriber("eyeinsky/**", lambda smp: got.append(smp.payload.to_bytes().decode()))
        while not stop.is_set():
            for r in s.get("eyeinsky/uav1/config", timeout=2.0):
                got.append(r.ok.payload.to_bytes().decode() if r.ok else r.err.payload.to_bytes().decode())
            time.sleep(0.3)
        s.close()

    th = threading.Thread(target=ground, daemon=True)
    th.start()
    st = OneBoxStages((10.0, 10.0, 20.0, 16.0))
    summary = run_session(
        cfg, out / "run", pipeline=Pipeline(st, st, st, NoClassifier(), st), source=Live(60)
    )
    stop.set()
    th.join(5.0)
    ap.stop()
    (out / "zenoh.json").write_text(json.dumps(got))
    print(json.dumps({"link_ups": summary.get("mavlink", {}).get("counters", {}).get("link_ups")}))


if __name__ == "__main__":
    main()
