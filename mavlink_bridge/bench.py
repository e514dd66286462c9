"""How much latency the MAVLink sink adds to the pipeline (``measure_sink_latency``)."""

from __future__ import annotations

import socket
import threading
import time

import numpy as np

from app.sinks.base import RunContext
from app.sinks.mavlink_sink import MavlinkSink
from mavlink_bridge.bridge import MavlinkBridge
from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.testing import make_result, make_track, wait_for
from perception.types import Bearing, CameraIntrinsics, GeoPoint, RangeEstimate


def _tracks(n: int, width: int, height: int, k: int, rng: np.random.Generator):
    out = []
    for i in range(n):
        x = (37 * i + 3 * k) % (width - 40)
        y = (53 * i + 2 * k) % (height - 30)
        out.append(
            make_track(
                i + 1,
                (x, y, x + 30 + i % 7, y + 20 + i % 5),
                label="drone" if i % 2 == 0 else "bird",
                score=0.5 + 0.02 * i,
                bearing=Bearing(0.01 * i, 0.02, 0.01 * i, 0.03, 0.1 * i, 0.03),
                range=RangeEstimate(100.0 + 10 * i, 20.0, "drone"),
                geo=GeoPoint(47.4 + 1e-5 * i + 1e-7 * k, 8.5 + 1e-5 * i, 550.0 + i, 10.0),
                time_since_update=int(rng.random() < 0.1),
            )
        )
    return out


def measure_sink_latency(
    n_tracks: int = 20,
    frames: int = 300,
    fps: float = 30.0,
    width: int = 1280,
    height: int = 720,
    all_outputs: bool = True,
) -> dict:
    """Feed ``frames`` synthetic results with ``n_tracks`` confirmed tracks through a MAVLink sink.

    The sink sends to a UDP socket on 127.0.0.1 that this function drains. Reports the time the
    pipeline thread spends in ``sink.write`` (what the sink adds to a frame's latency), the time
    from ``write`` until the bridge thread has sent the frame's messages, and what was received.
    With ``all_outputs`` the opt-in ADSB_VEHICLE and OBSTACLE_DISTANCE_3D are on too (worst case).
    """
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(0.05)
    port = rx.getsockname()[1]
    received = {"datagrams": 0, "bytes": 0}
    stop = threading.Event()

    def drain():
        while not stop.is_set():
            try:
                data = rx.recv(65536)
            except (TimeoutError, OSError):
                continue
            received["datagrams"] += 1
            received["bytes"] += len(data)

    th = threading.Thread(target=drain, daemon=True)
    th.start()
    cfg = MavlinkConfig(
        url=f"udpout:127.0.0.1:{port}",
        system_id=1,
        send_adsb=all_outputs,
        send_obstacle_distance_3d=all_outputs,
        output_queue_size=64,
    )
    bridge = MavlinkBridge(cfg)
    sink = MavlinkSink(bridge)
    rng = np.random.default_rng(0)
    results = [
        make_result(_tracks(n_tracks, width, height, k, rng), width, height, t=k / fps, seq=k)
        for k in range(frames)
    ]
    sink.open(
        RunContext(
            out_dir=None,
            modality="rgb",
            intrinsics=CameraIntrinsics.from_hfov(width, height, 0.6),
            fps=fps,
            simulated=True,
        )
    )
    write_us = []
    try:
        t_next = time.perf_counter()
        for r in results:
            t0 = time.perf_counter()
            sink.write(r)
            write_us.append((time.perf_counter() - t0) * 1e6)
            t_next += 1.0 / fps
            time.sleep(max(0.0, t_next - time.perf_counter()))
        wait_for(lambda: bridge.pending_frames() == 0, 2.0)
        time.sleep(0.1)
    finally:
        sink.close()
        stop.set()
        th.join(1.0)
        rx.close()
    w = np.asarray(write_us)
    p = np.asarray(bridge.process_ms) if bridge.process_ms else np.zeros(1)
    e = np.asarray(bridge.write_to_sent_ms) if bridge.write_to_sent_ms else np.zeros(1)
    c = bridge.counters
    return {
        "n_tracks": n_tracks,
        "frames": frames,
        "write_us_mean": float(w.mean()),
        "write_us_p50": float(np.percentile(w, 50)),
        "write_us_p99": float(np.percentile(w, 99)),
        "write_us_max": float(w.max()),
        "send_ms_mean": float(p.mean()),
        "send_ms_p99": float(np.percentile(p, 99)),
        "write_to_sent_ms_p50": float(np.percentile(e, 50)),
        "write_to_sent_ms_p99": float(np.percentile(e, 99)),
        "frames_sent": int(c["frames_sent"]),
        "frames_dropped": int(c["frames_dropped"]),
        "tx_messages": int(c["tx_messages"]),
        "datagrams_received": received["datagrams"],
        "bytes_received": received["bytes"],
    }


if __name__ == "__main__":
    import json

    print(json.dumps(measure_sink_latency(), indent=1))
