"""The versioned JSON Schemas of the published payloads (``schemas/*.v1.json`` in the repository)."""

from __future__ import annotations

import json
from functools import cache
from pathlib import Path
from typing import Any

from app.errors import InputError

SCHEMA_DIR = Path(__file__).resolve().parents[2] / "schemas"
# Payload kind -> schema file; the kind is also the last chunk of the Zenoh key it is published on.
SCHEMA_FILES = {
    "tracks": "tracks.v1.json",
    "detections": "detections.v1.json",
    "status": "status.v1.json",
}


@cache
def load_schema(kind: str) -> dict[str, Any]:
    """The JSON Schema of payload ``kind`` (``tracks``, ``detections`` or ``status``)."""
    if kind not in SCHEMA_FILES:
        raise KeyError(f"no schema for payload kind {kind!r}; known: {sorted(SCHEMA_FILES)}")
    path = SCHEMA_DIR / SCHEMA_FILES[kind]
    if not path.is_file():  # schemas/ lives in the source tree, beside the packages
        raise InputError(f"{path}: JSON Schema not found (schemas/ is part of the source checkout)")
    return json.loads(path.read_text())


@cache
def _validator(kind: str):
    import jsonschema

    schema = load_schema(kind)
    cls = jsonschema.validators.validator_for(schema)
    cls.check_schema(schema)
    return cls(schema)


def validation_errors(kind: str, payload: Any) -> list[str]:
    """Every way ``payload`` violates the schema of ``kind``, as ``path: message`` lines (empty if valid)."""
    errs = sorted(_validator(kind).iter_errors(payload), key=lambda e: list(e.absolute_path))
    return [f"{'/'.join(str(p) for p in e.absolute_path) or '<root>'}: {e.message}" for e in errs]


def kind_of_key(key: str) -> str | None:
    """Payload kind of a Zenoh key such as ``eyeinsky/uav1/tracks`` or ``.../tracks/latest``."""
    parts = key.split("/")
    for candidate in (parts[-1], parts[-2] if len(parts) >= 2 and parts[-1] == "latest" else None):
        if candidate in SCHEMA_FILES:
            return candidate
    return None
