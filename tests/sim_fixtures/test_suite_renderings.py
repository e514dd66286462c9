"""The suite renders what it rendered before its scenarios became data (frames, ground truth, poses).

The fixture ``data/suite_renderings.json`` was captured (``python -m tests.sim_fixtures.suite_capture``)
from the code whose ``build()`` was an if/elif over scenario names. Ground truth, poses and metadata must
match exactly. Images must match byte for byte (sha256); another CPU or OpenCV build may round a
pixel differently, so a mismatch still passes when the 8x8-block means stay within half a grey level —
set ``EYEINSKY_RENDER_STRICT=1`` to demand the bytes.
"""

from __future__ import annotations

import json
import os
from pathlib import Path

import numpy as np
import pytest

from tests.sim_fixtures.suite_capture import capture

FIXTURE = json.loads((Path(__file__).parent / "data" / "suite_renderings.json").read_text())
STRICT = os.environ.get("EYEINSKY_RENDER_STRICT") == "1"
# Every scenario at seed 0 in the default run; the second seed of a few whose builders draw the most.
QUICK = {k for k in FIXTURE if k.endswith("/0")} | {"S4/3", "S7/3", "S8/3", "M3/3", "M7/3", "X2/3", "T3/3"}


def _cases():
    for key in sorted(FIXTURE):
        marks = () if key in QUICK else (pytest.mark.slow,)
        yield pytest.param(key, marks=marks, id=key)


@pytest.mark.parametrize("key", list(_cases()))
def test_scenario_renders_as_before(key: str) -> None:
    name, seed = key.split("/")
    want = FIXTURE[key]
    got = json.loads(json.dumps(capture(name, int(seed))))
    assert got["num_frames"] == want["num_frames"]
    assert got["meta"] == want["meta"]
    for g, w in zip(got["frames"], want["frames"], strict=True):
        assert g["index"] == w["index"]
        assert g["gt"] == w["gt"], f"frame {w['index']}: ground truth differs"
        assert g["attitude"] == w["attitude"] and g["position"] == w["position"]
        for m, digest in w["sha256"].items():
            if g["sha256"][m] == digest:
                continue
            assert not STRICT, f"frame {w['index']} {m}: image bytes differ"
            diff = np.abs(np.array(g["thumb"][m]) - np.array(w["thumb"][m])).max()
            assert diff <= 0.5, f"frame {w['index']} {m}: image differs (block means by {diff:.2f})"
