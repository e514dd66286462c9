"""Export a trained detector checkpoint to ONNX (dynamic H/W), check it against torch, optionally int8 QDQ.

Usage::

    python -m training.onnx_export work/detector/ckpt_best.pt models/detector/eyeinsky_det.onnx
    python -m training.onnx_export CKPT OUT.onnx --int8 OUT_int8.onnx   # static QDQ, real frames
    python -m training.onnx_export CKPT OUT.onnx --int8 OUT_int8.onnx --calib-pool 'work/sim/pool/*.npz'
"""

from __future__ import annotations

import argparse
import contextlib
import json
import tempfile
from pathlib import Path

import numpy as np
import torch

from training.detector_model import OUT_STRIDE, CenterDetector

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


def calibration_frames(n: int = 64, seed: int = 0) -> list[np.ndarray]:
    """Real training-clip frames at inference resolution (320x256), for static int8 calibration."""
    from training.detector_data import load_cache

    rng = np.random.default_rng(seed)
    frames = []
    for sensor in ("IR", "RGB"):
        cache = load_cache(Path("work/detector"), "train", sensor)
        for i in rng.choice(len(cache), n // 2, replace=False):
            img = np.asarray(cache.images[int(i)])
            frames.append(np.repeat(img, 3, axis=2) if img.shape[2] == 1 else img)
    return frames


def calibration_frames_sim(pattern: str, n: int = 64, seed: int = 0) -> list[np.ndarray]:
    """Simulator pool frames (training seeds, RGB and thermal alike), for the simulated camera's int8."""
    import glob

    files = sorted(glob.glob(pattern))
    if not files:
        raise FileNotFoundError(f"--calib-pool: no simulator pool chunks match {pattern}")
    rng = np.random.default_rng(seed)
    frames = []
    for _ in range(n):
        imgs = np.load(files[int(rng.integers(len(files)))])["images"]
        img = imgs[int(rng.integers(len(imgs)))]
        h, w = (img.shape[0] // 16) * 16, (img.shape[1] // 16) * 16
        frames.append(np.ascontiguousarray(img[:h, :w]))
    return frames


def quantize_static_qdq(fp32_path: str | Path, out_path: str | Path, frames: list[np.ndarray]) -> Path:
    """Static int8 QDQ (uint8 activations, per-channel int8 weights) calibrated on real frames."""
    from onnxruntime.quantization import CalibrationDataReader, QuantFormat, QuantType, quantize_static
    from onnxruntime.quantization.shape_inference import quant_pre_process

    class Reader(CalibrationDataReader):
        def __init__(self) -> None:
            self.it = iter(frames)

        def get_next(self):
            f = next(self.it, None)
            if f is None:
                return None
            return {INPUT_NAME: f.transpose(2, 0, 1)[None].astype(np.float32)}

    fp32_path, out_path = Path(fp32_path).resolve(), Path(out_path).resolve()
    # The quantiser writes scratch models (shape-inference and augmented copies) into the working
    # directory; run it in a temporary one so nothing is left behind in the user's tree.
    with tempfile.TemporaryDirectory(prefix="eyeinsky-quant-") as tmp, contextlib.chdir(tmp):
        pre = Path(tmp) / "pre.onnx"
        # Symbolic shape inference cannot follow the dynamic-size Resize ops; ONNX shape inference is enough.
        quant_pre_process(str(fp32_path), str(pre), skip_symbolic_shape=True)
        quantize_static(
            str(pre),
            str(out_path),
            Reader(),
            quant_format=QuantFormat.QDQ,
            activation_type=QuantType.QUInt8,
            weight_type=QuantType.QInt8,
            per_channel=True,
        )
    return out_path


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("checkpoint")
    ap.add_argument("out")
    ap.add_argument("--int8", help="also write a static-QDQ int8 model here")
    ap.add_argument(
        "--calib-pool",
        help="calibrate the int8 model on frames of these simulator pool chunks (a glob), not real ones",
    )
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
        frames = calibration_frames_sim(args.calib_pool) if args.calib_pool else calibration_frames()
        q = quantize_static_qdq(path, args.int8, frames)
        print(json.dumps({"int8": str(q)}))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
