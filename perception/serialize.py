"""JSON-able views of pipeline results, shared by tracks.jsonl, Zenoh payloads and reports.

The layout is versioned by ``SCHEMA_VERSION``; ``schemas/`` holds the JSON Schema for it.
"""

from __future__ import annotations

import math
from dataclasses import asdict
from typing import Any

from perception.types import Detection, FrameResult, Track

SCHEMA_VERSION = 1


def _num(v: float | None, nd: int = 4) -> float | None:
    if v is None:
        return None
    v = float(v)
    return round(v, nd) if math.isfinite(v) else None


def box_list(box) -> list[float]:
    """Box as a list of four floats rounded to 0.01 px."""
    return [round(float(v), 2) for v in box]


def track_to_dict(t: Track) -> dict[str, Any]:
    """One track with every field."""
    return {
        "id": int(t.track_id),
        "box": box_list(t.box),
        "score": _num(t.score),
        "state": t.state.value,
        "label": t.label,
        "label_confidence": _num(t.label_confidence),
        "class_scores": {k: _num(v) for k, v in t.class_scores.items()},
        "locked": bool(t.class_locked),
        "age": int(t.age),
        "hits": int(t.hits),
        "time_since_update": int(t.time_since_update),
        "velocity_px_s": [_num(t.velocity[0], 2), _num(t.velocity[1], 2)],
        "bearing": None if t.bearing is None else {k: _num(v, 6) for k, v in asdict(t.bearing).items()},
        "range": None
        if t.range is None
        else {
            "range_m": _num(t.range.range_m, 2),
            "sigma_m": _num(t.range.sigma_m, 2),
            "prior_class": t.range.prior_class,
        },
        "geo": None
        if t.geo is None
        else {
            "lat_deg": _num(t.geo.lat_deg, 8),
            "lon_deg": _num(t.geo.lon_deg, 8),
            "alt_m": _num(t.geo.alt_m, 2),
            "sigma_m": _num(t.geo.sigma_m, 2),
        },
    }


def detection_to_dict(d: Detection) -> dict[str, Any]:
    """One detection (box, score, class id when the detector gives one)."""
    return {
        "box": box_list(d.box),
        "score": _num(d.score),
        "class_id": None if d.class_id is None else int(d.class_id),
    }


def frame_result_to_dict(r: FrameResult, include_detections: bool = True) -> dict[str, Any]:
    """One frame's result: the line written to tracks.jsonl and the Zenoh ``tracks`` payload."""
    out: dict[str, Any] = {
        "schema_version": SCHEMA_VERSION,
        "frame": int(r.frame.seq),
        "timestamp": _num(r.frame.timestamp, 6),
        "modality": r.frame.modality,
        "width": r.frame.width,
        "height": r.frame.height,
        "ego_motion": {"source": r.homography.source, "inlier_ratio": _num(r.homography.inlier_ratio, 3)},
        "tracks": [track_to_dict(t) for t in r.tracks],
    }
    if include_detections:
        out["detections"] = [detection_to_dict(d) for d in r.detections]
    return out
