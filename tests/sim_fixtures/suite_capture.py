"""Capture what the suite renders (image hashes, small thumbnails, ground truth, poses) for a fixture.

``python -m tests.sim_fixtures.suite_capture OUT.json`` writes the fixture that
``test_suite_renderings.py`` compares against; it was written from the code before the scenarios
became data, so the test proves the data-driven builder renders the same frames.
"""

from __future__ import annotations

import hashlib
import json
import sys

import numpy as np

from sim_fixtures.scenario import ALL_SCENARIOS, get_scenario

SEEDS = (0, 3)
SIZE = (64, 48)
MODALITIES = ("rgb", "thermal")


def _r(x: float) -> float:
    return round(float(x), 6)


def capture(name: str, seed: int) -> dict:
    """Frames first, middle and last of one scenario at one seed."""
    sc = get_scenario(name, seed=seed, width=SIZE[0], height=SIZE[1])
    out: dict = {"num_frames": sc.num_frames, "meta": json.loads(json.dumps(sc.meta(), default=str))}
    frames = []
    for i in (0, sc.num_frames // 2, sc.num_frames - 1):
        f = sc.render_frame(i, MODALITIES)
        a, p = f.attitude, f.position
        frames.append(
            {
                "index": i,
                "sha256": {m: hashlib.sha256(f.images[m].tobytes()).hexdigest() for m in MODALITIES},
                "thumb": {
                    m: np.round(f.images[m].mean(axis=2).reshape(6, 8, 8, 8).mean(axis=(1, 3)), 2).tolist()
                    for m in MODALITIES
                },
                "gt": [
                    [
                        g.track_id,
                        g.class_name,
                        [_r(v) for v in g.box],
                        None if g.distance_m is None else _r(g.distance_m),
                        _r(g.visibility),
                    ]
                    for g in f.gt
                ],
                "attitude": [_r(a.roll), _r(a.pitch), _r(a.yaw)],
                "position": [
                    round(p.lat_deg, 9),
                    round(p.lon_deg, 9),
                    _r(p.alt_m),
                    _r(p.vn),
                    _r(p.ve),
                    _r(p.vd),
                ],
            }
        )
    out["frames"] = frames
    return out


def main(path: str) -> None:
    data = {f"{n}/{s}": capture(n, s) for n in ALL_SCENARIOS for s in SEEDS}
    lines = [
        f"{json.dumps(k)}: {json.dumps(v, sort_keys=True, separators=(',', ':'))}" for k, v in data.items()
    ]
    with open(path, "w") as fh:
        fh.write("{\n" + ",\n".join(lines) + "\n}\n")


if __name__ == "__main__":
    main(sys.argv[1])
