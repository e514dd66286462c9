"""Every shipped model runs in the precision its folder's precision.json picks for the CPU kind."""

from __future__ import annotations

import json
import shutil

import pytest

from app.config import REPO_ROOT
from perception.classification.config import ClassifierConfig
from perception.classification.voting import build_track_classifier
from perception.detection import onnx_detector
from perception.detection.config import DetectorConfig
from perception.detection.cpu_features import (
    TWIN_SUFFIXES,
    chosen_precision,
    fp32_stem,
    pick_model,
    twin_path,
)

DET = REPO_ROOT / "models" / "detector"


def test_the_table_picks_per_model_camera_and_cpu_kind(tmp_path):
    for name in ("m.onnx", "m_int8.onnx", "lone.onnx"):
        (tmp_path / name).write_bytes(b"")
    table = {"m": {"rgb": {"dot": "int8", "no_dot": "fp32"}, "ir": {"dot": "fp32", "no_dot": "fp32"}}}
    (tmp_path / "precision.json").write_text(json.dumps(table))
    fp32, int8 = tmp_path / "m.onnx", tmp_path / "m_int8.onnx"
    assert pick_model(fp32, "rgb", True) == int8 and pick_model(int8, "rgb", False) == fp32
    assert pick_model(int8, "ir", True) == fp32
    assert pick_model(int8, "rgb", None) == int8  # CPU unknown: as configured
    assert chosen_precision(tmp_path / "lone.onnx", "rgb", True) is None  # not listed: as configured
    assert pick_model(tmp_path / "lone.onnx", "rgb", True) == tmp_path / "lone.onnx"
    (tmp_path / "m_int8.onnx").unlink()
    assert pick_model(fp32, "rgb", True) == fp32  # the twin is not there


def test_a_table_can_name_the_reduced_range_twin_per_cpu_kind(tmp_path):
    """``int8_rr`` (7-bit weights) is its own file beside the fp32 and full-range int8 twins; each of the
    three names the same model, so whichever file a config names, the table's pick loads."""
    for name in ("m.onnx", "m_int8.onnx", "m_rr_int8.onnx"):
        (tmp_path / name).write_bytes(b"")
    table = {"m": {"ir": {"dot": "int8", "no_dot": "int8_rr"}, "rgb": {"dot": "fp32", "no_dot": "int8_rr"}}}
    (tmp_path / "precision.json").write_text(json.dumps(table))
    files = {
        p: tmp_path / n
        for p, n in (("fp32", "m.onnx"), ("int8", "m_int8.onnx"), ("int8_rr", "m_rr_int8.onnx"))
    }
    for asked in files.values():
        assert fp32_stem(asked) == "m"
        assert pick_model(asked, "ir", True) == files["int8"]
        assert pick_model(asked, "ir", False) == files["int8_rr"]
        assert pick_model(asked, "rgb", True) == files["fp32"]
        assert pick_model(asked, "rgb", False) == files["int8_rr"]
    assert chosen_precision(files["fp32"], "rgb", False) == "int8_rr"
    (tmp_path / "precision.json").write_text(json.dumps({"m": {"ir": {"dot": "int4", "no_dot": "fp32"}}}))
    assert chosen_precision(files["fp32"], "ir", True) is None  # a precision it does not know: as configured


@pytest.mark.parametrize(
    ("model", "modality", "dot", "loaded"),
    [
        ("eyeinsky_det.onnx", "rgb", True, "eyeinsky_det.onnx"),  # int8 loses distant targets
        # as accurate per frame, but more false tracks: the real camera runs fp32 on every CPU
        ("eyeinsky_det.onnx", "ir", True, "eyeinsky_det.onnx"),
        ("eyeinsky_det_int8.onnx", "ir", True, "eyeinsky_det.onnx"),
        ("eyeinsky_det.onnx", "ir", False, "eyeinsky_det.onnx"),
        # full-range int8 saturates without dot products; the 7-bit twin scores as fp32 and runs faster
        ("eyeinsky_det_sim_int8.onnx", "rgb", False, "eyeinsky_det_sim_rr_int8.onnx"),
        ("eyeinsky_det_sim_int8.onnx", "ir", False, "eyeinsky_det_sim_rr_int8.onnx"),
        ("eyeinsky_det_sim.onnx", "ir", True, "eyeinsky_det_sim_rr_int8.onnx"),
        ("eyeinsky_det_sim_rr_int8.onnx", "rgb", True, "eyeinsky_det_sim_rr_int8.onnx"),
    ],
)
def test_the_shipped_detectors_load_the_precision_of_the_table(monkeypatch, model, modality, dot, loaded):
    monkeypatch.setattr(onnx_detector, "has_int8_dot_product", lambda: dot)
    cfg = DetectorConfig(model=f"models/detector/{model}")
    assert onnx_detector.build_detector(cfg, modality).path == DET / loaded
    as_given = cfg.model_copy(update={"precision": "as_given"})
    assert onnx_detector.build_detector(as_given, modality).path == DET / model


def test_the_shipped_table_lists_every_detector_and_encoder_with_its_file():
    for folder in (DET, REPO_ROOT / "models" / "classifier"):
        table = json.loads((folder / "precision.json").read_text())
        for stem, per_mod in table.items():
            if stem.startswith("_"):
                continue
            assert (folder / f"{stem}.onnx").is_file()
            for entry in per_mod.values():
                for kind in ("dot", "no_dot"):
                    assert entry[kind] in TWIN_SUFFIXES, (stem, kind)
                    assert twin_path(folder / f"{stem}.onnx", entry[kind]).is_file(), (stem, kind)


def test_encoders_go_through_the_same_pick(monkeypatch, tmp_path):
    from perception.classification import voting

    folder = tmp_path / "classifier"
    shutil.copytree(
        REPO_ROOT / "models" / "classifier", folder, ignore=shutil.ignore_patterns("*undistilled*")
    )
    (folder / "rgb_encoder_int8.onnx").write_bytes((folder / "rgb_encoder.onnx").read_bytes())
    table = {"rgb_encoder": {"rgb": {"dot": "int8", "no_dot": "fp32"}}}
    (folder / "precision.json").write_text(json.dumps(table))
    cfg = ClassifierConfig(
        rgb_encoder=str(folder / "rgb_encoder.onnx"), rgb_prototypes=str(folder / "prototypes_rgb.npz")
    )
    for dot, name in ((True, "rgb_encoder_int8.onnx"), (False, "rgb_encoder.onnx")):
        monkeypatch.setattr(voting, "has_int8_dot_product", lambda dot=dot: dot)
        assert build_track_classifier(cfg, "rgb").encoder.path == folder / name
