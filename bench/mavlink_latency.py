"""What the MAVLink output adds to a frame, and what reaches a peer: ``python -m bench.mavlink_latency``.

The sink sends to a UDP socket on 127.0.0.1 that a thread here drains; the pipeline-side timing is
the shared ``bench.sink_latency.measure_sink_latency`` (time spent in ``sink.write``), paced at the
camera rate. On top of it: the time from ``write`` until the bridge thread has sent the frame's
messages, the bridge's counters and what was received.
"""

from __future__ import annotations

import argparse
import json
import socket
import threading
import time
from typing import Any

import numpy as np

from app.sinks.mavlink_sink import MavlinkSink
from bench.sink_latency import default_context, measure_sink_latency
from mavlink_bridge.bridge import MavlinkBridge
from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.testing import wait_for


def measure_mavlink_latency(
    n_tracks: int = 20,
    frames: int = 300,
    fps: float = 30.0,
    width: int = 1280,
    height: int = 720,
    all_outputs: bool = True,
) -> dict[str, Any]:
    """``frames`` synthetic results with ``n_tracks`` tracks through a MAVLink sink to a local peer.

    With ``all_outputs`` the opt-in ADSB_VEHICLE and OBSTACLE_DISTANCE_3D are on too (worst case).
    Returns the ``measure_sink_latency`` keys (``mean_ms``, ``p50_ms``, ``p99_ms``, ``max_ms`` ...) plus
    ``send_ms_*``, ``write_to_sent_ms_*``, ``frames_sent``, ``frames_dropped``, ``tx_messages``,
    ``datagrams_received`` and ``bytes_received``.
    """
    rx = socket.socket(socket.AF_INET, socket.SOCK_DGRAM)
    rx.bind(("127.0.0.1", 0))
    rx.settimeout(0.05)
    received = {"datagrams": 0, "bytes": 0}
    stop = threading.Event()

    def drain() -> None:
        while not stop.is_set():
            try:
                data = rx.recv(65536)
            except (TimeoutError, OSError):
                continue
            received["datagrams"] += 1
            received["bytes"] += len(data)

    th = threading.Thread(target=drain, daemon=True)
    th.start()
    bridge = MavlinkBridge(
        MavlinkConfig(
            url=f"udpout:127.0.0.1:{rx.getsockname()[1]}",
            system_id=1,
            send_adsb=all_outputs,
            send_obstacle_distance_3d=all_outputs,
            output_queue_size=64,
        )
    )

    def flush(_sink) -> None:
        wait_for(lambda: bridge.pending_frames() == 0, 2.0)
        time.sleep(0.1)  # the last datagrams reach the drain thread

    try:
        res = measure_sink_latency(
            lambda: MavlinkSink(bridge),
            n_tracks=n_tracks,
            frames=frames,
            ctx=default_context(width, height),
            width=width,
            height=height,
            warmup=0,
            interval_s=1.0 / fps,
            before_close=flush,
        )
    finally:
        stop.set()
        th.join(1.0)
        rx.close()
    p = np.asarray(bridge.process_ms) if bridge.process_ms else np.zeros(1)
    e = np.asarray(bridge.write_to_sent_ms) if bridge.write_to_sent_ms else np.zeros(1)
    c = bridge.counters
    return {
        **res,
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


def main(argv: list[str] | None = None) -> int:
    """Print the measurement as JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tracks", type=int, default=20)
    ap.add_argument("--frames", type=int, default=300)
    ap.add_argument("--fps", type=float, default=30.0)
    args = ap.parse_args(argv)
    print(json.dumps(measure_mavlink_latency(args.tracks, args.frames, args.fps), indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
