"""Export a trained detector checkpoint to ONNX (dynamic H/W), check it against torch, optionally int8 QDQ.

Usage::

    python -m training.onnx_export work/detector/ckpt_best.pt models/detector/eyeinsky_det.onnx
    python -m training.onnx_export CKPT OUT.onnx --int8 OUT_int8.onnx   # static QDQ, real frames
    python -m training.onnx_export CKPT OUT.onnx --int8 OUT_int8.onnx --calib-pool 'work/sim/pool/*.npz'

The quantisation flags (``--reduce-range``, ``--keep-fp32``, ``--calib-method`` ...) are those of
``training.onnx_quantize``, which also quantises an existing fp32 ONNX without its checkpoint.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch

from training.detector_model import OUT_STRIDE, CenterDetector
from training.onnx_quantize import add_quant_args, frames_from_args, options_from_args, quantize_static_qdq

INPUT_NAME = "image"
OUTPUT_NAMES = ("heat", "ltrb", "cls")


def load_checkpoint(path: str | Path) -> CenterDetector:
    """Model with the weights of a ``detector_train`` checkpoint (no ImageNet download, no optimiser)."""
    ck = torch.load(path, map_location="cpu", weights_only=True)
    model = CenterDetector(pretrained=False)
    model.load_state_dict(ck["model"])
    return model.eval()


def export_onnx(
    model: CenterDetector, out_path: str | Path, meta: dict | None = None, opset: int = 17
) -> Path:
    """Write the model as ONNX with dynamic batch/height/width and return the path."""
    import onnx

    out_path = Path(out_path)
    out_path.parent.mkdir(parents=True, exist_ok=True)
    model = model.eval()
    dummy = torch.rand(1, 3, 256, 320) * 255
    axes = {INPUT_NAME: {0: "n", 2: "h", 3: "w"}}
    axes.update({k: {0: "n", 2: "h4", 3: "w4"} for k in OUTPUT_NAMES})
    torch.onnx.export(
        model,
        (dummy,),
        str(out_path),
        input_names=[INPUT_NAME],
        output_names=list(OUTPUT_NAMES),
        dynamic_axes=axes,
        opset_version=opset,
        dynamo=False,
    )
    m = onnx.load(str(out_path))
    info = {
        "format": "eyeinsky-centernet-v1",
        "input": "BGR float32 0..255, NCHW, H and W multiples of 16",
        "out_stride": str(OUT_STRIDE),
        "classes": "drone,bird,airplane,helicopter",
    }
    info.update({k: str(v) for k, v in (meta or {}).items()})
    for k, v in info.items():
        p = m.metadata_props.add()
        p.key, p.value = k, v
    onnx.save(m, str(out_path))
    return out_path


def check_against_torch(model: CenterDetector, onnx_path: str | Path, sizes=((256, 320), (352, 352))):
    """Largest absolute difference of the heatmap between torch and onnxruntime over ``sizes``."""
    import onnxruntime as ort

    sess = ort.InferenceSession(str(onnx_path), providers=["CPUExecutionProvider"])
    worst = 0.0
    rng = np.random.default_rng(0)
    for h, w in sizes:
        x = (rng.random((1, 3, h, w)) * 255).astype(np.float32)
        with torch.no_grad():
            ref = [o.numpy() for o in model(torch.from_numpy(x))]
        got = sess.run(None, {INPUT_NAME: x})
        worst = max(worst, float(np.abs(ref[0] - got[0]).max()))
        rel = np.abs(ref[1] - got[1]) / (np.abs(ref[1]) + 1.0)
        worst = max(worst, float(rel.max()))
    return worst


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint")
    ap.add_argument("out")
    ap.add_argument("--int8", help="also write a static-QDQ int8 model here")
    add_quant_args(ap)
    args = ap.parse_args(argv)
    ck = torch.load(args.checkpoint, map_location="cpu", weights_only=True)
    model = load_checkpoint(args.checkpoint)
    path = export_onnx(
        model,
        args.out,
        meta={"train_step": ck.get("step"), "train_minutes": round(ck.get("elapsed", 0) / 60, 1)},
    )
    diff = check_against_torch(model, path)
    print(json.dumps({"onnx": str(path), "max_diff_vs_torch": diff, "step": ck.get("step")}))
    if args.int8:
        q = quantize_static_qdq(path, args.int8, frames_from_args(args), options_from_args(args))
        print(json.dumps({"int8": str(q)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
