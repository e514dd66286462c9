"""Each shipped int8 twin that ``precision.json`` picks somewhere finds what its fp32 model finds.

Rendered simulator frames, both cameras, run on this machine's CPU (whichever kind it is): a
confident fp32 detection has an int8 one on the same target (IoU >= 0.7, score within 0.15), and a
confident int8 detection an fp32 one, but for a few near the threshold (at most 8 %). A twin whose
int16 sums saturate on a CPU without dot-product instructions misses far more: the full-range twin
of the simulator's model misses a fifth (RGB) to four fifths (thermal) of them there.
"""

from __future__ import annotations

import json

import numpy as np
import pytest

from app.config import REPO_ROOT
from perception.detection import DetectorConfig, build_detector
from perception.detection.cpu_features import twin_path
from perception.types import Frame
from sim_fixtures.samples import random_training_sample

DET = REPO_ROOT / "models" / "detector"
CONFIDENT = 0.4  # a detection this sure must have a partner; the partner may score a little lower
PARTNER = 0.25


def _picked_int8_twins() -> list[tuple[str, str, str]]:
    """(model stem, camera, int8 precision) for each int8 twin the shipped table picks on a CPU kind."""
    table = json.loads((DET / "precision.json").read_text())
    out = set()
    for stem, per_mod in table.items():
        if stem.startswith("_") or not stem.endswith("_sim"):
            continue  # the real-camera model is checked on real clips (its model card)
        for camera, entry in per_mod.items():
            out |= {(stem, camera, entry[k]) for k in ("dot", "no_dot") if entry[k] != "fp32"}
    return sorted(out)


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    ix = max(0.0, min(a[2], b[2]) - max(a[0], b[0]))
    iy = max(0.0, min(a[3], b[3]) - max(a[1], b[1]))
    inter = ix * iy
    return inter / ((a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter)


def _unmatched(a: list, b: list) -> list:
    """Detections of ``a`` scoring >= CONFIDENT with no detection of ``b`` on the same target."""
    return [
        (d.box.round(1).tolist(), round(d.score, 2))
        for d in a
        if d.score >= CONFIDENT
        and not any(
            e.score >= PARTNER and _iou(d.box, e.box) >= 0.7 and abs(e.score - d.score) <= 0.15 for e in b
        )
    ]


@pytest.mark.parametrize(("stem", "camera", "precision"), _picked_int8_twins())
def test_the_int8_twin_finds_what_fp32_finds_on_rendered_frames(stem, camera, precision):
    fp32 = DET / f"{stem}.onnx"
    cfg = DetectorConfig(
        model=str(fp32),
        precision="as_given",
        input_scale_rgb=1.0,
        box_scale_rgb=1.0,
        box_scale_ir=1.0,
        box_pad_rgb=0.0,
        box_pad_ir=0.0,
        threads=1,
        providers=["CPUExecutionProvider"],
    )
    modality, key = ("ir", "thermal") if camera == "ir" else ("rgb", "rgb")
    det32 = build_detector(cfg, modality)
    det8 = build_detector(cfg.model_copy(update={"model": str(twin_path(fp32, precision))}), modality)
    assert det8.path.name.endswith("_int8.onnx")
    rng = np.random.default_rng(7)
    n_confident, misses = 0, []
    for i in range(24):
        s = random_training_sample(rng, 352, 352, modalities=(key,))
        frame = Frame(image=s.images[key], timestamp=0.0, seq=i, modality=modality, intrinsics=s.intrinsics)
        a, b = det32.detect(frame), det8.detect(frame)
        n_confident += sum(d.score >= CONFIDENT for d in a)
        misses += [("fp32 only", i, m) for m in _unmatched(a, b)]
        misses += [("int8 only", i, m) for m in _unmatched(b, a)]
    assert n_confident >= 30  # the frames hold targets the model is sure of
    assert len(misses) <= 0.08 * n_confident, misses


@pytest.mark.parametrize(("stem", "camera", "precision"), _picked_int8_twins())
def test_the_int8_twin_computes_its_exact_integer_arithmetic_on_this_cpu(stem, camera, precision):
    """The twin's fused integer kernels give what its QDQ graph computes with no integer kernel at all
    (graph optimisation off: dequantised fp32, the sums a VNNI/AMX CPU makes exactly), so nothing
    saturates here and its accuracy is the same on every CPU kind. A full-range twin on a CPU without
    dot products differs by five times the bound or more."""
    import onnxruntime as ort

    path = twin_path(DET / f"{stem}.onnx", precision)

    def session(fused: bool):
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = 1
        if not fused:
            opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_DISABLE_ALL
        return ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])

    fused, exact = session(True), session(False)
    rng = np.random.default_rng(11)
    key = "thermal" if camera == "ir" else "rgb"
    worst = 0.0
    for _ in range(4):
        img = random_training_sample(rng, 224, 224, modalities=(key,)).images[key]
        img = img if img.ndim == 3 else np.repeat(img[:, :, None], 3, axis=2)
        x = {"image": np.ascontiguousarray(img.transpose(2, 0, 1)[None], dtype=np.float32)}
        worst = max(worst, float(np.abs(fused.run(["heat"], x)[0] - exact.run(["heat"], x)[0]).max()))
    assert worst < 0.06
