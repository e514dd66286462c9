"""The models benchmark times every shipped ONNX file, with and without its mirrored TTA."""

from __future__ import annotations

import json

from app.config import load_app_config
from bench import models
from perception.detection.cpu_features import TWIN_SUFFIXES, has_int8_dot_product


def test_models_benchmark_covers_each_model_size_and_tta_setting():
    cfg = load_app_config()
    data, md = models.run(cfg, runs=2, warmup=1, sizes=((96, 80),), precision_sizes=((96, 80),))
    prec = data["precision"]
    # Both shipped detectors, both cameras, every twin timed, the pick of this CPU, the one loaded.
    assert {(r["model"], r["camera"]) for r in prec} == {
        (m, c) for m in ("eyeinsky_det", "eyeinsky_det_sim") for c in ("rgb", "ir")
    }
    assert all(r["fp32_ms"] > 0 and r["int8_ms"] > 0 and r["picked"] in TWIN_SUFFIXES for r in prec)
    # the simulated camera's 7-bit twin is timed beside the others, and the table picks it on either
    # CPU kind (where the CPU kind cannot be told, no table pick applies)
    sim = [r for r in prec if r["model"] == "eyeinsky_det_sim"]
    assert sim and all(r["int8_rr_ms"] > 0 for r in sim)
    if has_int8_dot_product() is not None:
        assert all(r["picked"] == "int8_rr" for r in sim)
    assert "int8_rr median ms" in md
    if has_int8_dot_product() is not None:  # the detector section names the twin it timed
        assert "Loaded on this CPU: rgb eyeinsky_det_sim_rr_int8.onnx, ir eyeinsky_det_sim_rr_int8.onnx" in md
    assert {(r["model"], r["camera"]) for r in prec if r["default"]} == {
        ("eyeinsky_det_sim", "rgb"),
        ("eyeinsky_det_sim", "ir"),
    }
    assert "int8 vs fp32" in md
    det = data["detector"]
    want = {(m, t) for m in ("rgb", "ir") for t in (False, True)}
    assert {(r["modality"], r["flip_tta"]) for r in det} == want
    assert all(r["frame"] == "96x80" and 0 < r["min_ms"] <= r["median_ms"] for r in det)
    enc = data["encoders"]
    assert {(r["model"], r["crops"], r["flip_tta"]) for r in enc} == {
        (m, n, t) for m in ("rgb encoder", "ir encoder") for n in models.CROP_BATCHES for t in (False, True)
    }
    assert {r["file"] for r in enc} == {cfg.classifier.rgb_encoder, cfg.classifier.ir_encoder}
    assert all(r["input"] == "96x96" and r["median_ms"] > 0 for r in enc)
    assert md.count("\n| rgb encoder |") == 2 * len(models.CROP_BATCHES)


def test_models_command_writes_its_table(tmp_path, capsys, monkeypatch):
    from app.cli import main

    monkeypatch.setattr(models, "DETECTOR_SIZES", ((64, 64),))
    monkeypatch.setattr(models, "CROP_BATCHES", (1,))
    monkeypatch.setattr(models, "PRECISION_SIZES", ((64, 64),))
    out = tmp_path / "b"
    assert main(["bench", "models", "--frames", "2", "--out", str(out)]) == 0
    text = capsys.readouterr().out
    assert "Detector ONNX latency" in text and "Crop encoder ONNX latency" in text
    saved = json.loads((out / "models.json").read_text())
    assert len(saved["detector"]) == 4 and len(saved["encoders"]) == 4
