"""A target whose class is uncertain gets a wide range and is not sent as ADSB_VEHICLE or
OBSTACLE_DISTANCE_3D; the skip is counted. A locked airplane, whose range keeps its class's size
spread, goes out as traffic but not as an obstacle. Decoded by a real MAVLink peer on loopback."""

from __future__ import annotations

import time

import numpy as np

from app.sinks.base import RunContext
from app.sinks.mavlink_sink import build_mavlink_sink
from mavlink_bridge.config import MavlinkConfig
from mavlink_bridge.mav import connect
from mavlink_bridge.testing import free_udp_port, make_result, make_track
from perception.geometry import TargetGeometry
from perception.types import CameraIntrinsics, Frame, GeoPoint

W, H = 320, 240
INTR = CameraIntrinsics.from_hfov(W, H, 0.6)


def _tracks():
    frame = Frame(np.zeros((H, W, 3), np.uint8), 0.0, 0, "rgb", INTR)
    sure = make_track(1, (100, 100, 106, 106), class_scores={"drone": 0.9, "bird": 0.1}, class_locked=True)
    unsure = make_track(
        2, (200, 100, 206, 106), class_scores={"drone": 0.5, "airplane": 0.3, "helicopter": 0.2}
    )
    plane = make_track(
        3,
        (40, 60, 52, 64),
        label="airplane",
        class_scores={"airplane": 0.95, "drone": 0.05},
        class_locked=True,
    )
    geometry = TargetGeometry()
    for t in (sure, unsure, plane):
        geometry.annotate(t, frame, None, None)
        t.geo = GeoPoint(47.0 + 1e-4 * t.track_id, 8.0, 600.0)
    return sure, unsure, plane


def _rel(t) -> float:
    return t.range.sigma_m / t.range.range_m


def test_an_uncertain_class_goes_out_with_its_spread_but_not_as_traffic_or_obstacle():
    sure, unsure, plane = _tracks()
    cfg0 = MavlinkConfig()
    assert _rel(sure) < cfg0.max_range_sigma_rel < _rel(plane) < cfg0.adsb_max_range_sigma_rel < _rel(unsure)
    port = free_udp_port()
    peer = connect(f"udpin:127.0.0.1:{port}", 255, 190)
    cfg = MavlinkConfig(
        url=f"udpout:127.0.0.1:{port}", system_id=7, send_adsb=True, send_obstacle_distance_3d=True
    )
    sink = build_mavlink_sink(cfg)
    got = []
    try:
        sink.open(RunContext(out_dir=None, modality="rgb", intrinsics=INTR, fps=20.0, simulated=True))
        for k in range(20):
            sink.write(make_result([sure, unsure, plane], W, H, t=k / 20, seq=k))
            end = time.monotonic() + 0.05
            while time.monotonic() < end:
                m = peer.recv_match(blocking=True, timeout=0.02)
                if m is not None:
                    got.append(m)
        counters = sink.bridge.status()["counters"]
    finally:
        sink.close()
        peer.close()
    adsb = [m for m in got if m.get_type() == "ADSB_VEHICLE"]
    obst = [m for m in got if m.get_type() == "OBSTACLE_DISTANCE_3D"]
    assert adsb and obst
    assert {m.callsign for m in adsb} == {"DRN0001", "AIR0003"}
    assert {m.obstacle_id for m in obst} == {1}
    assert counters["targets_range_too_uncertain"] >= 10  # once per frame the bridge sent
