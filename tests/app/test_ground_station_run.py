"""A simulated run seen from the ground: the RTP/UDP H.264 stream decoded by a real decoder (PyAV/FFmpeg),
run.mcap read back with the ``mcap`` reader, and the Foxglove WebSocket reached by a client speaking its
subprotocol. One run feeds all three (it is the expensive part)."""

from __future__ import annotations

import dataclasses
import json
import struct
import threading
import time
from pathlib import Path

import cv2
import numpy as np
import pytest
import websocket
from mcap.reader import make_reader

from app.config import load_app_config
from app.runtime.session import run_session
from app.sinks.base import RunContext
from app.sinks.h264 import CLOCK_HZ
from app.sinks.overlay import annotate
from bench.rtp_receiver import RtpReceiver, free_rtp_port
from mavlink_bridge.testing import free_tcp_port
from perception.types import FrameResult, TrackState


class Capture:
    """Keeps every result with a private copy of its picture (the reference the decoded video is held to)."""

    name = "capture"

    def __init__(self) -> None:
        self.results: list[FrameResult] = []

    def open(self, ctx: RunContext) -> None:
        pass

    def write(self, result: FrameResult) -> None:
        result.frame.image = result.frame.image.copy()
        self.results.append(result)

    def close(self) -> None:
        pass


class FoxgloveWsClient:
    """Connects (retrying until the server is up), subscribes to one topic, collects its messages."""

    def __init__(self, port: int, topic: str) -> None:
        self.port, self.topic = port, topic
        self.messages: list[bytes] = []
        self.subprotocol: str | None = None
        self.channels: dict[str, dict] = {}
        self._stop = threading.Event()
        self._thread = threading.Thread(target=self._run, daemon=True)

    def start(self) -> FoxgloveWsClient:
        self._thread.start()
        return self

    def _run(self) -> None:
        ws = None
        while ws is None and not self._stop.is_set():
            try:
                ws = websocket.create_connection(
                    f"ws://127.0.0.1:{self.port}",
                    subprotocols=["foxglove.sdk.v1", "foxglove.websocket.v1"],
                    timeout=1,
                )
            except OSError:
                time.sleep(0.05)
        if ws is None:
            return
        self.subprotocol = ws.getsubprotocol()
        sub_id = 7
        subscribed = False
        while not self._stop.is_set():
            try:
                op, data = ws.recv_data()
            except websocket.WebSocketTimeoutException:
                continue
            except (websocket.WebSocketException, OSError):
                break
            if op == websocket.ABNF.OPCODE_TEXT:
                msg = json.loads(data)
                if msg.get("op") == "advertise":
                    for ch in msg["channels"]:
                        self.channels[ch["topic"]] = ch
                    if not subscribed and self.topic in self.channels:
                        ch_id = self.channels[self.topic]["id"]
                        ws.send(
                            json.dumps(
                                {"op": "subscribe", "subscriptions": [{"id": sub_id, "channelId": ch_id}]}
                            )
                        )
                        subscribed = True
            elif op == websocket.ABNF.OPCODE_BINARY and data[0] == 0x01:
                (sid,) = struct.unpack_from("<I", data, 1)
                if sid == sub_id:
                    self.messages.append(bytes(data[1 + 4 + 8 :]))
        ws.close()

    def stop(self) -> None:
        self._stop.set()
        self._thread.join(5)


def _luma(bgr: np.ndarray) -> np.ndarray:
    return cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY).astype(float)


def _box_share(got, raw, want, box) -> float | None:
    """How much of the overlay's change from the scene, along ``box``'s outline, ``got`` carries (1: all).

    None where the overlay barely changed that outline (a box line on a background of its colour).
    """
    h, w = got.shape[:2]
    x1, y1, x2, y2 = (int(round(float(v))) for v in box)
    x1, x2, y1, y2 = max(0, x1), min(w - 1, x2), max(0, y1), min(h - 1, y2)
    edge = np.zeros(got.shape[:2], bool)
    edge[y1, x1 : x2 + 1] = edge[y2, x1 : x2 + 1] = True
    edge[y1 : y2 + 1, x1] = edge[y1 : y2 + 1, x2] = True
    dw = (want - raw)[edge]
    drawn = np.abs(dw) > 20
    if drawn.sum() < 10:
        return None
    return float(((got - raw)[edge][drawn] * dw[drawn]).sum() / (dw[drawn] ** 2).sum())


@pytest.fixture(scope="module")
def ground_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("ground")
    rtp_port, ws_port = free_rtp_port(), free_tcp_port()
    rx = RtpReceiver(rtp_port, idle_timeout_s=4.0).start()
    ws = FoxgloveWsClient(ws_port, "/camera/annotations").start()
    cfg = load_app_config(
        overrides={
            "source": {"spec": "sim:M2", "sim_duration_s": 1.0},
            "runtime": {"progress": False, "evaluate": False},
            "outputs": {"video": False, "mot": False},
            "stream": {"enabled": True, "port": rtp_port, "pace": False},
            "foxglove": {"websocket": True, "port": ws_port},
        }
    )
    cap = Capture()
    summary = run_session(cfg, out / "run", extra_sinks=[cap])
    ws.stop()
    frames = rx.wait_idle(20)
    return {"summary": summary, "decoded": frames, "rx": rx, "ws": ws, "cap": cap, "out": out / "run"}


def test_the_stream_of_a_simulated_run_decodes_with_each_box_where_the_track_is(ground_run):
    summary, decoded, cap = ground_run["summary"], ground_run["decoded"], ground_run["cap"]
    st = summary["sinks"]["stream"]
    assert ground_run["rx"].error is None
    assert st["failure"] is None and st["frames_sent"] == summary["frames"] == len(cap.results) > 20
    assert len(decoded) >= 0.95 * st["frames_sent"]
    assert (decoded[0].width, decoded[0].height) == (cap.results[0].frame.width, cap.results[0].frame.height)
    assert "stream_encode" in summary["latency_ms"]  # the encode stage is in the per-stage table

    # FFmpeg's RTP demuxer starts the clock at the first packet; later stamps are within a frame of ours.
    ts0 = cap.results[0].frame.timestamp
    sent_pts = [round((r.frame.timestamp - ts0) * CLOCK_HZ) for r in cap.results]
    ticks = sent_pts[1] - sent_pts[0]
    by_index = {}
    for d in decoded:
        i = int(np.argmin([abs(p - d.pts) for p in sent_pts]))
        assert abs(sent_pts[i] - d.pts) < ticks / 2
        by_index[i] = d

    fractions: list[float] = []
    shifted: list[float] = []
    for i, r in enumerate(cap.results):
        shown = [
            t
            for t in r.tracks
            if t.state == TrackState.CONFIRMED and t.time_since_update == 0 and (t.box[2] - t.box[0]) >= 8
        ]
        if i not in by_index or not shown:
            continue
        # Luma: full resolution in yuv420p, where a 1-px box line survives (chroma is halved).
        raw, got = _luma(r.frame.image), _luma(by_index[i].image)
        want = _luma(annotate(r))
        # The control: the same boxes drawn 10 px off their place, which the picture must not hold.
        off = dataclasses.replace(r, tracks=[dataclasses.replace(t, box=t.box + 10.0) for t in r.tracks])
        want_off = _luma(annotate(off))
        for t in shown:
            share = _box_share(got, raw, want, t.box)
            if share is not None:
                fractions.append(share)
                shifted.append(_box_share(got, raw, want_off, t.box + 10.0) or 0.0)
    assert len(fractions) >= 5
    print("overlay share in place", np.round(fractions, 2), "10 px off", np.round(shifted, 2))
    assert np.mean(fractions) >= 0.8 and min(fractions) >= 0.5, fractions
    assert np.mean(shifted) <= 0.3, shifted  # found at its place, not merely somewhere


def test_run_mcap_holds_video_annotations_locations_one_annotation_per_frame(ground_run):
    path: Path = ground_run["out"] / "run.mcap"
    counts: dict[str, int] = {}
    schemas: dict[str, str] = {}
    with path.open("rb") as f:
        reader = make_reader(f)
        for schema, channel, _msg in reader.iter_messages():
            counts[channel.topic] = counts.get(channel.topic, 0) + 1
            schemas[channel.topic] = schema.name if schema else channel.message_encoding
    frames = ground_run["summary"]["frames"]
    assert counts["/camera/annotations"] == frames
    assert schemas["/camera/annotations"] == "foxglove.ImageAnnotations"
    assert schemas["/camera/h264"] == "foxglove.CompressedVideo" and counts["/camera/h264"] == frames
    assert counts["/tracks"] == frames and counts["/egomotion"] == frames and counts["/telemetry"] == frames
    assert schemas["/targets/location"] == "foxglove.LocationFix" and counts["/targets/location"] > 0
    assert schemas["/vehicle/location"] == "foxglove.LocationFix" and counts["/vehicle/location"] == frames


def _varint(buf: bytes, i: int) -> tuple[int, int]:
    v = shift = 0
    while True:
        b = buf[i]
        i += 1
        v |= (b & 0x7F) << shift
        shift += 7
        if not b & 0x80:
            return v, i


def _pb_bytes_field(buf: bytes, field: int) -> bytes:
    """A length-delimited field of a protobuf message (the SDK encodes but does not decode)."""
    i = 0
    while i < len(buf):
        key, i = _varint(buf, i)
        num, wt = key >> 3, key & 7
        if wt == 2:
            n, i = _varint(buf, i)
            if num == field:
                return buf[i : i + n]
            i += n
        elif wt == 0:
            _, i = _varint(buf, i)
        elif wt == 1:
            i += 8
        elif wt == 5:
            i += 4
        else:
            raise ValueError(f"wire type {wt}")
    raise KeyError(field)


def test_the_mcap_video_decodes_with_a_real_decoder(ground_run):
    import av

    codec = av.CodecContext.create("h264", "r")
    n = 0
    with (ground_run["out"] / "run.mcap").open("rb") as f:
        for _s, _ch, msg in make_reader(f).iter_messages(topics=["/camera/h264"]):
            assert _pb_bytes_field(msg.data, 4) == b"h264"
            # one message = one access unit, as Foxglove's CompressedVideo requires
            n += len(codec.decode(av.Packet(_pb_bytes_field(msg.data, 3))))
    n += len(codec.decode(None))
    assert n == ground_run["summary"]["frames"]


def test_a_foxglove_websocket_client_receives_the_annotations(ground_run):
    ws = ground_run["ws"]
    assert ws.subprotocol in ("foxglove.sdk.v1", "foxglove.websocket.v1")
    assert "/camera/annotations" in ws.channels and "/camera/h264" in ws.channels
    assert len(ws.messages) >= 5
    # ImageAnnotations (protobuf): field 2 the box outlines, field 3 the captions (TextAnnotation.text = 3).
    captions = []
    for m in ws.messages:
        try:
            _pb_bytes_field(m, 2)
            captions.append(_pb_bytes_field(_pb_bytes_field(m, 3), 3).decode())
        except KeyError:
            continue  # a frame with nothing tracked: an empty annotations message
    assert captions and all(c.startswith("#") and "| det " in c for c in captions), captions[:3]
