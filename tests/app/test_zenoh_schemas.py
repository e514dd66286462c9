"""The committed JSON Schemas describe exactly what serialize.py and the Zenoh sink produce."""

from __future__ import annotations

import copy
import json

import jsonschema
import numpy as np
import pytest

from app.sinks.base import RunContext
from app.sinks.schemas import SCHEMA_DIR, kind_of_key, load_schema, validation_errors
from app.sinks.zenoh_config import ZenohConfig
from app.sinks.zenoh_sink import ZenohSink, detections_payload
from bench.sink_latency import synthetic_result
from perception.serialize import frame_result_to_dict
from perception.types import Homography


def test_schema_files_are_valid_json_schemas():
    files = sorted(p.name for p in SCHEMA_DIR.glob("*.v1.json"))
    assert files == ["detections.v1.json", "status.v1.json", "tracks.v1.json"]
    for kind in ("tracks", "detections", "status"):
        schema = load_schema(kind)
        jsonschema.Draft202012Validator.check_schema(schema)
        assert schema["properties"]["schema_version"] == {"const": 1}


def test_tracks_payload_validates_with_and_without_optional_parts():
    r = synthetic_result(7, 12)
    for include in (True, False):
        d = json.loads(json.dumps(frame_result_to_dict(r, include_detections=include)))
        assert validation_errors("tracks", d) == []
    # tracks with no bearing/range/geo (no attitude) and non-finite numbers (serialised as null)
    for t in r.tracks:
        t.bearing = t.range = t.geo = None
        t.score = float("nan")
    r.homography = Homography.identity()
    d = json.loads(json.dumps(frame_result_to_dict(r)))
    assert d["tracks"][0]["score"] is None
    assert validation_errors("tracks", d) == []


def test_schema_rejects_drift_from_the_layout():
    d = frame_result_to_dict(synthetic_result(1, 3))
    bad = copy.deepcopy(d)
    bad["tracks"][0]["colour"] = "red"  # a field serialize.py does not write
    assert any("colour" in e for e in validation_errors("tracks", bad))
    bad = copy.deepcopy(d)
    del bad["tracks"][1]["box"]
    assert any(e.startswith("tracks/1") and "box" in e for e in validation_errors("tracks", bad))
    bad = copy.deepcopy(d)
    bad["schema_version"] = 2
    assert validation_errors("tracks", bad)
    bad = copy.deepcopy(d)
    bad["tracks"][0]["state"] = "confused"
    assert validation_errors("tracks", bad)


def test_detections_payload_validates():
    d = json.loads(json.dumps(detections_payload(synthetic_result(3, 5))))
    assert len(d["detections"]) == 5
    assert validation_errors("detections", d) == []
    d["detections"][0]["box"] = [1, 2, 3]
    assert validation_errors("detections", d)


def test_status_payload_validates():
    sink = ZenohSink(ZenohConfig(enabled=True))
    sink._ctx = RunContext(
        out_dir=None,
        modality="ir",
        intrinsics=None,
        fps=25.0,
        vehicle="uav3",
        model_versions={"detector": "yolo-v1"},
    )
    sink.set_link_state("mavlink", "lost")
    sink.add_link("camera", lambda: "up")
    sink.add_link("broken", lambda: 1 / 0)
    status = json.loads(json.dumps(sink._status("running")))
    assert validation_errors("status", status) == []
    assert status["links"] == {"zenoh": "up", "mavlink": "lost", "camera": "up", "broken": "unknown"}
    assert status["fps"] is None and status["latency_ms"] is None  # nothing written yet
    sink._last_result_info = {
        "timings_ms": {"detect": float("nan"), "total": 31.25},
        "total": 3,
        "confirmed": 1,
    }
    status = json.loads(json.dumps(sink._status("running"), allow_nan=False))
    assert status["latency_ms"] == 31.25 and status["timings_ms"]["detect"] is None
    assert status["tracks"] == {"total": 3, "confirmed": 1}
    assert validation_errors("status", status) == []
    # A live run's load shedding, as the run registers it.
    from app.runtime.load_shedding import LoadShedder

    class _Det:
        flip_tta = True

    shedder = LoadShedder.for_source(_Det(), 30.0)
    sink.add_status_source("load_shedding", shedder.report)
    status = json.loads(json.dumps(sink._status("running"), allow_nan=False))
    assert status["load_shedding"] == {
        "interval_ms": 33.33,
        "flip_pass_on": True,
        "frames_without_flip_pass": 0,
        "times_shed": 0,
    }
    assert validation_errors("status", status) == []
    status["load_shedding"]["flip_pass_on"] = "yes"
    assert validation_errors("status", status)


@pytest.mark.parametrize(
    "key, kind",
    [
        ("eyeinsky/uav1/tracks", "tracks"),
        ("eyeinsky/uav1/tracks/latest", "tracks"),
        ("eyeinsky/uav1/status", "status"),
        ("eyeinsky/uav1/video", None),
        ("eyeinsky/uav1/config", None),
    ],
)
def test_kind_of_key(key, kind):
    assert kind_of_key(key) == kind


def test_synthetic_boxes_are_inside_the_frame():
    r = synthetic_result(299, 20)
    boxes = np.array([t.box for t in r.tracks])
    assert (boxes[:, 0] >= 0).all() and (boxes[:, 2] <= r.frame.width).all()
    assert (boxes[:, 1] >= 0).all() and (boxes[:, 3] <= r.frame.height).all()
