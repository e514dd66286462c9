"""The int8 model gives way to its fp32 twin on a CPU without 8-bit dot-product instructions."""

from __future__ import annotations

from perception.detection import onnx_detector
from perception.detection.config import DetectorConfig
from perception.detection.cpu_features import cpu_flags, has_int8_dot_product
from perception.detection.onnx_detector import build_detector, model_choice

SKYLAKE = "processor\t: 0\nmodel name\t: Xeon\nflags\t\t: fpu avx2 avx512f avx512bw\n\nprocessor\t: 1\n"
SAPPHIRE = "processor\t: 0\nflags\t\t: fpu avx2 avx512f avx512_vnni amx_int8 amx_tile\n"
ARM_DOT = "processor\t: 0\nFeatures\t: fp asimd evtstrm aes crc32 asimddp\n"


def test_cpu_flags_and_int8_dot_product_from_cpuinfo(tmp_path):
    assert {"avx512f", "avx2"} <= cpu_flags(SKYLAKE) and "avx512_vnni" not in cpu_flags(SKYLAKE)
    for text, expected in ((SKYLAKE, False), (SAPPHIRE, True), (ARM_DOT, True), ("processor: 0\n", None)):
        f = tmp_path / "cpuinfo"
        f.write_text(text)
        assert has_int8_dot_product(f) is expected
    assert has_int8_dot_product(tmp_path / "missing") is None  # macOS: no /proc/cpuinfo


def test_the_fp32_twin_stands_in_only_where_int8_dot_product_is_known_to_lack(tmp_path):
    int8, twin, lone = tmp_path / "det_int8.onnx", tmp_path / "det.onnx", tmp_path / "other_int8.onnx"
    for f in (int8, twin, lone):
        f.write_bytes(b"")
    cfg = DetectorConfig()  # the twin for IR only
    assert model_choice(int8, cfg, "ir", False) == twin
    assert model_choice(int8, cfg, "ir", True) == int8
    assert model_choice(int8, cfg, "ir", None) == int8  # cannot tell: keep what was asked for
    assert model_choice(int8, cfg, "rgb", False) == int8
    assert model_choice(int8, DetectorConfig(int8_fp32_twin=["rgb", "ir"]), "rgb", False) == twin
    assert model_choice(lone, cfg, "ir", False) == lone  # no twin beside it
    assert model_choice(twin, cfg, "ir", False) == twin  # already fp32


def test_the_simulated_camera_loads_the_twin_its_precision_table_names(monkeypatch):
    """The default (simulated) camera asks for the int8 file; each camera and CPU kind loads the twin
    ``models/detector/precision.json`` names (today the 7-bit int8 twin on both kinds: full-range
    int8 lost F1 on the simulator without dot products, fp32 is slower)."""
    import json
    from pathlib import Path

    from app.config import load_app_config
    from perception.detection.cpu_features import fp32_stem, twin_path

    cfg = load_app_config(None, {"source": {"spec": "sim:M2"}}).detector
    assert cfg.model.endswith("_int8.onnx")
    table = json.loads((Path(__file__).resolve().parents[3] / "models/detector/precision.json").read_text())
    rows = table[fp32_stem(Path(cfg.model))]
    for dot, key in ((False, "no_dot"), (True, "dot")):
        monkeypatch.setattr(onnx_detector, "has_int8_dot_product", lambda dot=dot: dot)
        for camera, modality in (("rgb", "rgb"), ("ir", "ir")):
            det = build_detector(cfg, modality)
            want = twin_path(Path(cfg.model), rows[camera][key]).name
            assert det.path.name == want and det.path.is_file(), (camera, key)
