"""Pre-render simulator training samples for the detector into ``sim_pool_NNN.npz`` chunks.

Rendering one sample takes seconds on this CPU, far longer than a training step's share, so the trainer
reads a pool of pre-rendered samples (each render gives paired RGB, thermal and pseudo-IR images with the
same boxes) and re-augments them.

Usage: ``nice -n 10 python -m training.detector_simpool --out work/detector --chunks 8``
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from perception.types import CLASS_NAMES


def render_chunk(rng: np.random.Generator, n: int, width: int = 320, height: int = 256) -> dict:
    """``n`` renders -> arrays: images (3n, H, W, 3), box_start (3n+1,), boxes (M, 4), cls (M,)."""
    from sim_fixtures.samples import random_training_sample

    idx = {name: i for i, name in enumerate(CLASS_NAMES)}
    images, starts, boxes, cls = [], [0], [], []
    for _ in range(n):
        s = random_training_sample(rng, width=width, height=height)
        b = [g.box for g in s.gt]
        c = [idx.get(g.class_name, 0) for g in s.gt]
        for key in ("rgb", "thermal", "pseudo_ir"):
            if key not in s.images:
                continue
            images.append(s.images[key])
            boxes.extend(b)
            cls.extend(c)
            starts.append(len(boxes))
    return {
        "images": np.stack(images),
        "box_start": np.asarray(starts, np.int64),
        "boxes": np.asarray(boxes, np.float32).reshape(-1, 4),
        "cls": np.asarray(cls, np.int64),
    }


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="work/detector")
    ap.add_argument("--chunks", type=int, default=8)
    ap.add_argument("--per-chunk", type=int, default=25)
    ap.add_argument("--seed", type=int, default=123)
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    for k in range(args.chunks):
        path = out / f"sim_pool_{k:03d}.npz"
        if path.is_file():
            continue
        chunk = render_chunk(np.random.default_rng(args.seed + k), args.per_chunk)
        tmp = out / f"tmp_sim_{k:03d}.npz"
        np.savez(tmp, **chunk)
        tmp.replace(path)
        print(f"{path}: {len(chunk['images'])} images, {len(chunk['boxes'])} boxes", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
