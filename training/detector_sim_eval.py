"""Per-frame detection scores of detector ONNX files on rendered suite frames, through the runtime.

Each model runs as the simulated camera runs it: the ``detector:`` blocks of ``configs/default.yaml``
and ``configs/profiles/sim.yaml`` (full-resolution input, raw boxes, small boxes refined to the blob,
the thermal camera's flip TTA), only ``model`` swapped and the named file scored as given. Frames are
every ``--every``-th rendered frame (30 fps) of each scenario over ``--duration`` seconds. Greedy IoU
>= 0.5 matching by score; P/R/F1 at score 0.35 and at the best threshold, AP50,
overall and per scenario. Tuning seeds 0-4 are where models are chosen.

Usage: ``python -m training.detector_sim_eval MODEL.onnx [MODEL2.onnx ...] --seeds 0-4 --json out.json``
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np

from common.config_loading import read_yaml
from perception.detection.config import DetectorConfig
from perception.detection.onnx_detector import build_detector
from perception.types import Frame
from training.detector_eval import DetectionStats

ROOT = Path(__file__).resolve().parents[1]
MODALITIES = {"rgb": "rgb", "thermal": "ir"}  # image key -> runtime modality
# P/R/F1 are read at this score (the model card's operating point); the runtime keeps lower scores
# for BYTE's second association, so AP50 and the best-threshold F1 are reported as well.
FIXED_THRESHOLD = 0.35


def sim_detector_config(model: str | Path, threads: int = 2) -> DetectorConfig:
    """The simulated camera's detector settings with ``model`` in place, the file scored as given."""
    block: dict = {}
    for p in ("configs/default.yaml", "configs/profiles/sim.yaml"):
        block.update(read_yaml(ROOT / p).get("detector") or {})
    block.update(model=str(Path(model).resolve()), model_ir=None, precision="as_given", threads=threads)
    return DetectorConfig(**block)


def _seeds(text: str) -> list[int]:
    a, _, b = text.partition("-")
    return list(range(int(a), int(b or a) + 1))


def evaluate(
    models: list[str],
    seeds: list[int],
    scenarios: list[str] | None = None,
    every: int = 10,
    duration_s: float = 8.0,
    image_keys: tuple[str, ...] = ("rgb", "thermal"),
    threads: int = 2,
) -> dict:
    """``{model: {image_key: {"all": {...}, scenario: {...}}}}``, all models on the same frames."""
    from sim_fixtures.scenario import SUITE_DEFAULT, get_scenario

    names = scenarios or SUITE_DEFAULT
    dets = {
        (m, k): build_detector(sim_detector_config(m, threads), MODALITIES[k])
        for m in models
        for k in image_keys
    }
    stats: dict = {(m, k): {} for m in models for k in image_keys}
    for seed in seeds:
        for name in names:
            sc = get_scenario(name, seed=seed, duration_s=duration_s)
            for fi in range(0, sc.num_frames, every):
                f = sc.render_frame(fi, image_keys)
                gt = np.asarray([g.box for g in f.gt], np.float32).reshape(-1, 4)
                for k in image_keys:
                    frame = Frame(
                        image=f.images[k],
                        timestamp=fi / sc.fps,
                        seq=fi,
                        modality=MODALITIES[k],
                        intrinsics=sc.intrinsics,
                    )
                    for m in models:
                        out = dets[(m, k)].detect(frame)
                        boxes = np.asarray([d.box for d in out], np.float32).reshape(-1, 4)
                        scores = np.asarray([d.score for d in out], np.float32)
                        stats[(m, k)].setdefault(name, DetectionStats()).add(boxes, scores, gt)
    res: dict = {}
    for (m, k), per in stats.items():
        allst = DetectionStats()
        for st in per.values():
            allst = allst.merged(st)
        row = {"all": {**allst.at(FIXED_THRESHOLD), "best": allst.best_f1(), "AP50": allst.ap50()}}
        for name, st in per.items():
            row[name] = {**st.at(FIXED_THRESHOLD), "AP50": st.ap50()}
        res.setdefault(m, {})[k] = row
    return res


def print_table(res: dict) -> None:
    """Overall rows, then per-scenario F1 side by side."""
    print("| model | camera | P | R | F1 | best F1 (thr) | AP50 |")
    print("|---|---|---|---|---|---|---|")
    for m, per_k in res.items():
        for k, row in per_k.items():
            a = row["all"]
            print(
                f"| {Path(m).name} | {k} | {a['P']:.3f} | {a['R']:.3f} | {a['F1']:.3f} | "
                f"{a['best']['F1']:.3f} ({a['best']['threshold']:.2f}) | {a['AP50']:.3f} |"
            )
    models = list(res)
    for k in next(iter(res.values())):
        names = [n for n in res[models[0]][k] if n != "all"]
        print(f"\n{k}: per-scenario F1 / AP50")
        print("| scenario | " + " | ".join(Path(m).name for m in models) + " |")
        print("|---|" + "---|" * len(models))
        for n in names:
            cells = [f"{res[m][k][n]['F1']:.2f} / {res[m][k][n]['AP50']:.2f}" for m in models]
            print(f"| {n} | " + " | ".join(cells) + " |")


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("models", nargs="+")
    ap.add_argument("--seeds", default="0-4", help="'A-B' inclusive (tuning seeds 0-4)")
    ap.add_argument("--scenarios", default=None, help="comma-separated (default: the accuracy suite)")
    ap.add_argument("--every", type=int, default=10, help="every n-th rendered frame (30 fps)")
    ap.add_argument("--duration", type=float, default=8.0)
    ap.add_argument("--cameras", default="rgb,thermal")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--json", default=None, help="write the full results here")
    args = ap.parse_args(argv)
    seeds = _seeds(args.seeds)
    if any(s >= 1016 for s in seeds):
        ap.error("seeds 1016 and up are the fresh held-out seeds: not evaluated here")
    t0 = time.time()
    res = evaluate(
        args.models,
        seeds,
        args.scenarios.split(",") if args.scenarios else None,
        args.every,
        args.duration,
        tuple(args.cameras.split(",")),
        args.threads,
    )
    print_table(res)
    print(
        f"\nseeds {args.seeds}, every {args.every}th frame of {args.duration:g} s, {time.time() - t0:.0f} s"
    )
    if args.json:
        Path(args.json).write_text(json.dumps({"seeds": seeds, "every": args.every, "res": res}, indent=1))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
