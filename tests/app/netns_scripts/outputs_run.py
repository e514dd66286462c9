"""A run writing video + tracks.jsonl + mot.txt from a stub pipeline, for the kill and full-disk tests.

argv: OUT_DIR N_FRAMES WIDTH HEIGHT PACED(0|1). Noise frames (incompressible: a full disk comes
fast). Prints "frame <seq>" per frame fed when PACED, and the summary as JSON at the end.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np
from one_box_stages import OneBoxStages

from app.config import load_app_config
from app.runtime.build import NoClassifier
from app.runtime.pipeline import Pipeline
from app.runtime.session import run_session
from app.sources.base import SourceInfo, SourceItem
from perception.types import CameraIntrinsics, Frame


class Noise:
    def __init__(self, n: int, w: int, h: int, paced: bool):
        self.info = SourceInfo(
            "noise", "rgb", 30.0, CameraIntrinsics.from_hfov(w, h, 0.6), live=False, num_frames=n
        )
        self.warnings: list[str] = []
        self.n, self.w, self.h, self.paced = n, w, h, paced
        self.rng = np.random.default_rng(0)

    def __iter__(self):
        for i in range(self.n):
            if self.paced:
                time.sleep(1 / 30)
                print(f"frame {i}", flush=True)
            img = self.rng.integers(0, 256, (self.h, self.w, 3), dtype=np.uint8)
            yield SourceItem(Frame(img, i / 30, i, "rgb", self.info.intrinsics))

    def close(self):
        pass


def main() -> None:
    out, n, w, h, paced = (
        Path(sys.argv[1]),
        int(sys.argv[2]),
        int(sys.argv[3]),
        int(sys.argv[4]),
        sys.argv[5] == "1",
    )
    cfg = load_app_config(overrides={"runtime": {"progress": False, "evaluate": False}})
    st = OneBoxStages((10.0, 10.0, 40.0, 30.0))
    summary = run_session(
        cfg, out, pipeline=Pipeline(st, st, st, NoClassifier(), st), source=Noise(n, w, h, paced)
    )
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
