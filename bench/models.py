"""ONNX latency per model: the detector per frame size and camera, the crop encoders per batch size.

Each with and without its mirrored test-time augmentation (``detector.flip_tta_*``,
``classifier.flip_tta_*``), so the cost of turning it on is read off one table.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np

from app.config import AppConfig
from bench.common import md_table
from bench.detector_latency import measure_latency, time_calls
from perception.classification.encoder import OnnxEncoder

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


def run(
    cfg: AppConfig, runs: int = 50, warmup: int = 5, sizes: tuple[tuple[int, int], ...] | None = None
) -> tuple[dict[str, Any], str]:
    """Latency of the configured detector (its ``threads``, as the pipeline runs it) and encoders (1 thread).

    Args:
        cfg: the app config; its detector and classifier paths are the models measured.
        runs: timed calls per row, after ``warmup`` untimed ones.
        sizes: detector frame sizes (width, height); default :data:`DETECTOR_SIZES`.
    """
    sizes = sizes or DETECTOR_SIZES
    det_rows: list[dict[str, Any]] = []
    d = cfg.detector
    for modality in ("rgb", "ir"):
        path = d.model_ir if modality == "ir" and d.model_ir else d.model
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
                det_rows.append({**r, "file": str(path), "flip_tta": tta})
    c = cfg.classifier
    enc_rows = _encoder_rows(Path(c.rgb_encoder), "rgb encoder", runs, warmup)
    enc_rows += _encoder_rows(Path(c.ir_encoder), "ir encoder", runs, warmup)
    md = (
        f"## Detector ONNX latency ({Path(d.model).name}; resize + onnxruntime + decode, "
        f"{d.threads} threads)\n\n"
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
    return {"runs": runs, "detector": det_rows, "encoders": enc_rows}, md
