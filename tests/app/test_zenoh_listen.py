"""``eyeinsky listen`` user errors and record layout, plus the sink without an importable zenoh."""

from __future__ import annotations

import os
import socket
import sys

import pytest

from app.cli import main
from app.commands.listen import sample_record
from app.sinks.base import RunContext
from app.sinks.zenoh_config import ZenohConfig
from app.sinks.zenoh_sink import ZenohSink
from bench.sink_latency import synthetic_result


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def test_bad_endpoint_is_a_one_line_error(capsys):
    assert main(["listen", "--connect", "127.0.0.1:7447", "--count", "1"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith("eyeinsky listen: error: --connect/--listen: not a zenoh endpoint")
    assert "\n" not in err


@pytest.mark.parametrize("flag", ["--key", "--query"])
def test_bad_key_expression_is_a_one_line_error(flag, capsys):
    assert main(["listen", flag, "eyeinsky//uav1", "--count", "1"]) == 1
    err = capsys.readouterr().err.strip()
    assert err.startswith(f"eyeinsky listen: error: {flag} 'eyeinsky//uav1': not a zenoh key expression")
    assert "\n" not in err


def test_client_without_router_is_a_one_line_error(capsys):
    rc = main(["listen", "--mode", "client", "--connect", f"tcp/127.0.0.1:{free_port()}", "--count", "1"])
    assert rc == 1
    err = capsys.readouterr().err.strip()
    assert "cannot open zenoh session" in err and "Unable to connect" in err
    assert "\n" not in err and ".rs:" not in err


def test_query_without_answer_says_so(capsys):
    port = free_port()
    rc = main(
        [
            "listen",
            "--connect",
            f"tcp/127.0.0.1:{port}",
            "--query",
            "eyeinsky/uav1/config",
            "--query-timeout",
            "0.5",
        ]
    )
    assert rc == 1
    assert "no reply to eyeinsky/uav1/config within 0.5 s" in capsys.readouterr().err


def test_record_into_missing_directory_is_an_input_error(tmp_path, capsys):
    assert main(["listen", "--record", str(tmp_path / "nope" / "r.jsonl"), "--count", "1"]) == 1
    assert "does not exist" in capsys.readouterr().err


def test_sample_record_validates_json_and_summarises_binary():
    good = b'{"schema_version": 1}'
    rec = sample_record("eyeinsky/uav1/tracks", "put", "application/json;tracks.v1", good, validate=True)
    assert rec["payload"] == {"schema_version": 1} and rec["valid"] is False and rec["errors"]
    rec = sample_record("eyeinsky/uav1/video", "put", "image/jpeg", b"\xff\xd8" * 10, validate=True)
    assert rec["payload"] is None and rec["bytes"] == 20 and "valid" not in rec
    rec = sample_record("eyeinsky/uav1/status", "put", "application/json", b"{not json", validate=True)
    assert rec["valid"] is False and "decode_error" in rec


def test_sink_degrades_when_zenoh_cannot_be_imported(monkeypatch, caplog):
    monkeypatch.setitem(sys.modules, "zenoh", None)  # `import zenoh` raises ImportError
    sink = ZenohSink(ZenohConfig(enabled=True, listen=[f"tcp/127.0.0.1:{free_port()}"]))
    sink.open(RunContext(out_dir=None, modality="rgb", intrinsics=None, fps=30.0))
    assert not sink.active and "not importable" in sink.degraded_reason
    assert any("continuing without Zenoh output" in r.getMessage() for r in caplog.records)
    sink.write(synthetic_result(0, 2))
    sink.close()


def test_required_sink_raises_a_one_line_config_error(monkeypatch):
    from app.errors import ConfigError

    monkeypatch.setitem(sys.modules, "zenoh", None)
    sink = ZenohSink(ZenohConfig(enabled=True, required=True))
    with pytest.raises(ConfigError, match=r"^zenoh: eclipse-zenoh is not importable"):
        sink.open(RunContext(out_dir=None, modality="rgb", intrinsics=None, fps=30.0))


def test_listen_records_and_saves_video_frames(tmp_path):
    import json
    import threading
    import time

    import cv2
    import numpy as np

    port = free_port()
    sink = ZenohSink(
        ZenohConfig(enabled=True, listen=[f"tcp/127.0.0.1:{port}"], video=True, video_max_fps=20)
    )
    sink.open(RunContext(out_dir=None, modality="rgb", intrinsics=None, fps=30.0))
    rec = tmp_path / "video.jsonl"
    argv = [
        "listen",
        "--connect",
        f"tcp/127.0.0.1:{port}",
        "--key",
        "eyeinsky/uav1/video",
        "--count",
        "2",
        "--video-dir",
        str(tmp_path / "frames"),
        "--record",
        str(rec),
        "-q",
        "--timeout",
        "8",
    ]
    rc: list[int] = []
    listener = threading.Thread(target=lambda: rc.append(main(argv)))
    listener.start()
    image = np.full((120, 160, 3), 90, np.uint8)
    seq = 0
    while listener.is_alive() and seq < 400:
        sink.write(synthetic_result(seq, 3, width=160, height=120, image=image))
        seq += 1
        time.sleep(0.02)
    listener.join(5)
    sink.close()
    assert rc == [0]
    lines = [json.loads(x) for x in rec.read_text().splitlines()]
    assert [x["encoding"] for x in lines] == ["image/jpeg", "image/jpeg"]
    for x in lines:
        img = cv2.imread(x["file"])
        assert img.shape == (120, 160, 3) and x["bytes"] == os.path.getsize(x["file"])
