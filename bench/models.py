"""ONNX latency per model: the detector per frame size and camera, the crop encoders per batch size.

Each with and without its mirrored test-time augmentation (``detector.flip_tta_*``,
``classifier.flip_tta_*``), so the cost of turning it on is read off one table.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from app.config import AppConfig, resolve_repo_path
from bench.common import md_table
from bench.detector_latency import measure_interleaved, measure_latency, time_calls
from perception.classification.encoder import OnnxEncoder
from perception.detection.cpu_features import (
    TWIN_SUFFIXES,
    chosen_precision,
    fp32_stem,
    has_int8_dot_product,
    pick_model,
    precision_table,
    twin_path,
)
from perception.detection.onnx_detector import model_choice

PRECISION_SIZES = ((360, 360), (640, 512))

DETECTOR_SIZES = ((360, 360), (640, 512), (1280, 720))
CROP_BATCHES = (1, 4, 16)


def _encoder_rows(path: Path, name: str, runs: int, warmup: int) -> list[dict[str, Any]]:
    rows = []
    rng = np.random.default_rng(0)
    enc = OnnxEncoder(path, threads=1)
    side = enc.input_size
    for tta in (False, True):
        enc.flip_tta = tta
        for n in CROP_BATCHES:
            crops = [rng.integers(0, 255, (side, side, 3), dtype=np.uint8) for _ in range(n)]
            timing = time_calls(enc.embed, crops, runs, warmup)
            rows.append(
                {
                    "model": name,
                    "file": str(path),
                    "crops": n,
                    "input": f"{side}x{side}",
                    "flip_tta": tta,
                    **timing,
                }
            )
    return rows


def precision_rows(
    cfg: AppConfig, runs: int, warmup: int, precision_sizes: tuple[tuple[int, int], ...] = PRECISION_SIZES
) -> list[dict[str, Any]]:
    """int8 vs fp32 detector ms per shipped model, camera and frame size (the twins' calls alternate),
    the precision ``precision.json`` picks on this CPU, and whether this config loads it."""
    dot = has_int8_dot_product()
    d = cfg.detector
    folder = resolve_repo_path(d.model).parent
    used = {
        m: fp32_stem(resolve_repo_path(d.model_ir if m == "ir" and d.model_ir else d.model))
        for m in ("rgb", "ir")
    }
    as_given = d.model_copy(update={"precision": "as_given", "flip_tta_rgb": False, "flip_tta_ir": False})
    rows = []
    for stem, per_mod in precision_table(folder).items():
        if stem.startswith("_") or not isinstance(per_mod, dict):
            continue
        fp32 = folder / f"{stem}.onnx"
        twins = {p: twin_path(fp32, p) for p in TWIN_SUFFIXES}
        for modality in per_mod:
            for w, h in precision_sizes:
                present = {name: path for name, path in twins.items() if path.is_file()}
                timing = measure_interleaved(
                    present, (w, h), modality, runs, warmup, threads=d.threads, cfg=as_given
                )
                ms: dict[str, float] = {}
                for name, r in timing.items():
                    ms[name + "_ms"] = r["median_ms"]
                    ms[name + "_min_ms"] = r["min_ms"]
                loaded = pick_model(fp32, modality, dot)
                picked = chosen_precision(fp32, modality, dot) or next(
                    (p for p, t in twins.items() if t == loaded), "fp32"
                )
                rows.append(
                    {
                        "model": stem,
                        "camera": modality,
                        "frame": f"{w}x{h}",
                        **{f"{p}_{k}": ms.get(f"{p}_{k}") for p in TWIN_SUFFIXES for k in ("ms", "min_ms")},
                        "picked": picked,
                        "default": used[modality] == stem,
                        "why": str(per_mod[modality].get("why", "")),
                    }
                )
    return rows


def _precision_md(rows: list[dict[str, Any]], dot: bool | None) -> str:
    kind = {True: "with int8 dot-product instructions", False: "without int8 dot-product instructions"}
    head = f"## int8 vs fp32 (detector, no TTA; this CPU: {kind.get(dot, 'unknown')})\n\n"
    # A column pair per twin any row has (fp32 and int8 always; int8_rr, 7-bit weights, where shipped).
    precs = [p for p in TWIN_SUFFIXES if p in ("fp32", "int8") or any(r.get(p + "_ms") for r in rows)]
    cols = [(p, k) for k in ("ms", "min_ms") for p in precs]

    def cell(v):
        return "-" if v is None else v

    return head + md_table(
        ["model", "camera", "frame"]
        + [f"{p} {'median' if k == 'ms' else 'min'} ms" for p, k in cols]
        + ["picked here", "this config loads it"],
        [
            [r["model"], r["camera"], r["frame"]]
            + [cell(r.get(f"{p}_{k}")) for p, k in cols]
            + [r["picked"], "yes" if r["default"] else ""]
            for r in rows
        ],
    )


def run(
    cfg: AppConfig,
    runs: int = 50,
    warmup: int = 5,
    sizes: tuple[tuple[int, int], ...] | None = None,
    precision_sizes: tuple[tuple[int, int], ...] | None = None,
) -> tuple[dict[str, Any], str]:
    """Latency of the configured detector (its ``threads``, as the pipeline runs it) and encoders (1 thread).

    Args:
        cfg: the app config; its detector and classifier paths are the models measured.
        runs: timed calls per row, after ``warmup`` untimed ones.
        sizes: detector frame sizes (width, height); default :data:`DETECTOR_SIZES`.
    """
    sizes = sizes or DETECTOR_SIZES
    prec_rows = precision_rows(cfg, runs, warmup, precision_sizes or PRECISION_SIZES)
    det_rows: list[dict[str, Any]] = []
    d = cfg.detector
    loaded = {}
    for modality in ("rgb", "ir"):
        path = d.model_ir if modality == "ir" and d.model_ir else d.model
        loaded[modality] = model_choice(resolve_repo_path(path), d, modality, has_int8_dot_product()).name
        for tta in (False, True):
            tcfg = d.model_copy(update={"flip_tta_rgb": tta, "flip_tta_ir": tta})
            for r in measure_latency(
                path,
                sizes=list(sizes),
                modalities=(modality,),
                runs=runs,
                warmup=warmup,
                threads=d.threads,
                cfg=tcfg,
            ):
                det_rows.append({**r, "file": str(path), "loaded": loaded[modality], "flip_tta": tta})
    c = cfg.classifier
    enc_rows = _encoder_rows(Path(c.rgb_encoder), "rgb encoder", runs, warmup)
    enc_rows += _encoder_rows(Path(c.ir_encoder), "ir encoder", runs, warmup)
    md = (
        _precision_md(prec_rows, has_int8_dot_product())
        + "\n\n"
        + f"## Detector ONNX latency ({Path(d.model).name}; resize + onnxruntime + decode, "
        f"{d.threads} threads)\n\nLoaded on this CPU: rgb {loaded['rgb']}, ir {loaded['ir']} "
        "(precision.json's pick).\n\n"
        + md_table(
            ["frame", "camera", "model input", "flip TTA", "median ms", "p90 ms", "min ms"],
            [
                [
                    r["frame"],
                    r["modality"],
                    r["input"],
                    "on" if r["flip_tta"] else "off",
                    r["median_ms"],
                    r["p90_ms"],
                    r["min_ms"],
                ]
                for r in det_rows
            ],
        )
        + "\n\n## Crop encoder ONNX latency (crops to embeddings, 1 thread)\n\n"
        + md_table(
            ["model", "input", "crops", "flip TTA", "median ms", "p90 ms", "min ms"],
            [
                [
                    r["model"],
                    r["input"],
                    r["crops"],
                    "on" if r["flip_tta"] else "off",
                    r["median_ms"],
                    r["p90_ms"],
                    r["min_ms"],
                ]
                for r in enc_rows
            ],
        )
    )
    data = {"runs": runs, "precision": prec_rows, "detector": det_rows, "encoders": enc_rows}
    return data, md
