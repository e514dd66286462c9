"""A target whose class is uncertain gets a wide range and is not sent as ADSB_VEHICLE or
OBSTACLE_DISTANCE_3D; the skip is counted. Decoded by a real MAVLink peer on loopback."""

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
    geometry = TargetGeometry()
    for t in (sure, unsure):
        geometry.annotate(t, frame, None, None)
        t.geo = GeoPoint(47.0 + 1e-4 * t.track_id, 8.0, 600.0)
    return sure, unsure


def test_an_uncertain_class_goes_out_with_its_spread_but_not_as_traffic_or_obstacle():
    sure, unsure = _tracks()
    assert sure.range.sigma_m / sure.range.range_m < 0.6 < unsure.range.sigma_m / unsure.range.range_m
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
            sink.write(make_result([sure, unsure], W, H, t=k / 20, seq=k))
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
    assert {m.callsign for m in adsb} == {"DRN0001"}
    assert {m.obstacle_id for m in obst} == {1}
    assert counters["targets_range_too_uncertain"] >= 10  # once per frame the bridge sent
