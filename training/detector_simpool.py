"""Pre-render simulator training samples for the detector into ``.npz`` chunks.

Rendering is far slower than a training step's share, so the trainer reads a pool of pre-rendered
samples and re-augments them. Two kinds of chunk:

- ``sim_pool_NNN.npz``: random single frames (``sim_fixtures.samples``: paired RGB, thermal and
  pseudo-IR with the same boxes, 2-120 px targets of every class).
- ``sim_suite_sSEED.npz`` (``--suite``): frames of every scenario of the table (accuracy suite and the
  SITL replays: trees, ground clutter, horizon targets, the X-class birds/airplanes/helicopters) built
  at one TRAINING seed, at the simulated camera's own size, RGB and thermal. Only seeds 100-999 are
  accepted: the lower seeds tune the tracker and classifier, and 1000 and up are held out.

Usage: ``nice -n 10 python -m training.detector_simpool --out work/detector --chunks 8`` or
``nice -n 10 python -m training.detector_simpool --suite --out work/detector_sim/pool --seeds 100-160``
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

from perception.types import CLASS_NAMES

TRAIN_SEEDS = range(100, 1000)  # the seed range training data may use (see the module docstring)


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
    return _pack(images, starts, boxes, cls)


def render_suite_chunk(
    seed: int,
    frames_per_scenario: int = 4,
    scenarios: list[str] | None = None,
    modalities: tuple[str, ...] = ("rgb", "thermal"),
    width: int = 360,
    height: int = 360,
) -> dict:
    """Random frames of each scenario built at training ``seed`` -> the same arrays as ``render_chunk``.

    Frame indices are drawn uniformly over each scenario's own length, so empty frames (negatives)
    come in as often as the scenario has them.
    """
    from sim_fixtures.scenario import ALL_SCENARIOS, get_scenario

    if seed not in TRAIN_SEEDS:
        raise ValueError(f"suite pool seed {seed} is outside the training seeds 100-999")
    idx = {name: i for i, name in enumerate(CLASS_NAMES)}
    rng = np.random.default_rng([seed, 4242])
    images, starts, boxes, cls = [], [0], [], []
    for name in scenarios or ALL_SCENARIOS:
        sc = get_scenario(name, seed=seed, width=width, height=height)
        picks = rng.choice(sc.num_frames, size=min(frames_per_scenario, sc.num_frames), replace=False)
        for fi in sorted(int(i) for i in picks):
            f = sc.render_frame(fi, modalities)
            b = [g.box for g in f.gt]
            c = [idx.get(g.class_name, 0) for g in f.gt]
            for key in modalities:
                images.append(f.images[key])
                boxes.extend(b)
                cls.extend(c)
                starts.append(len(boxes))
    return _pack(images, starts, boxes, cls)


def _pack(images: list, starts: list[int], boxes: list, cls: list) -> dict:
    return {
        "images": np.stack(images),
        "box_start": np.asarray(starts, np.int64),
        "boxes": np.asarray(boxes, np.float32).reshape(-1, 4),
        "cls": np.asarray(cls, np.int64),
    }


def _write(out: Path, name: str, chunk: dict) -> None:
    """Write through a temporary file so a reader never sees a torn chunk."""
    tmp = out / f"tmp_{name}"
    np.savez(tmp, **chunk)
    Path(str(tmp) + ".npz").replace(out / f"{name}.npz")
    print(f"{out / name}.npz: {len(chunk['images'])} images, {len(chunk['boxes'])} boxes", flush=True)


def _seed_range(text: str) -> range:
    a, _, b = text.partition("-")
    return range(int(a), int(b or a) + 1)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default="work/detector")
    ap.add_argument("--chunks", type=int, default=8)
    ap.add_argument("--per-chunk", type=int, default=25)
    ap.add_argument("--seed", type=int, default=123)
    ap.add_argument("--suite", action="store_true", help="render scenario frames (one chunk per seed)")
    ap.add_argument("--seeds", default="100-139", help="--suite: training seeds, 'A-B' inclusive")
    ap.add_argument("--frames", type=int, default=4, help="--suite: frames per scenario and seed")
    args = ap.parse_args(argv)
    out = Path(args.out)
    out.mkdir(parents=True, exist_ok=True)
    if args.suite:
        seeds = _seed_range(args.seeds)
        bad = [s for s in seeds if s not in TRAIN_SEEDS]
        if bad:
            ap.error(f"--seeds must lie in 100-999 (training seeds), got {bad[0]}")
        for s in seeds:
            if not (out / f"sim_suite_s{s}.npz").is_file():
                _write(out, f"sim_suite_s{s}", render_suite_chunk(s, args.frames))
        return 0
    for k in range(args.chunks):
        if not (out / f"sim_pool_{k:03d}.npz").is_file():
            _write(
                out, f"sim_pool_{k:03d}", render_chunk(np.random.default_rng(args.seed + k), args.per_chunk)
            )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
