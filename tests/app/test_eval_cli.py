"""``eyeinsky eval ...`` end to end on small MOT folders."""

from __future__ import annotations

import json

from app.cli import main
from evaluation.io import write_mot_gt, write_mot_pred
from evaluation.sequences import EvalBox, Sequence


def _gt(name: str, frames: int = 30) -> Sequence:
    boxes = [EvalBox(f, 1, (10 + f, 20, 30 + f, 35), label="drone") for f in range(frames)]
    boxes += [EvalBox(f, 2, (200 - 2 * f, 80, 216 - 2 * f, 92), label="bird") for f in range(5, frames)]
    return Sequence(name, boxes, num_frames=frames, meta={"description": f"test {name}"})


def _folders(tmp_path, switch: bool = False):
    for name in ("S1", "M1"):
        g = _gt(name)
        write_mot_gt(g, tmp_path / "gt" / name)
        pred = [
            EvalBox(
                b.frame,
                5 if (switch and name == "M1" and b.track_id == 1 and b.frame >= 15) else b.track_id,
                b.box,
                0.9,
                b.label,
            )
            for b in g.boxes
        ]
        write_mot_pred(Sequence(name, pred), tmp_path / "pred" / f"{name}.txt")


def test_eval_tracking_folder_mode_writes_report(tmp_path, capsys):
    _folders(tmp_path, switch=True)
    out = tmp_path / "out"
    rc = main(
        [
            "eval",
            "tracking",
            "--gt",
            str(tmp_path / "gt"),
            "--pred",
            str(tmp_path / "pred"),
            "--out",
            str(out),
            "--title",
            "unit",
        ]
    )
    assert rc == 0
    assert "IDSW 1" in capsys.readouterr().out
    data = json.loads((out / "report.json").read_text())
    seqs = data["tracking"]["per_sequence"]
    assert seqs["S1"]["hota"] == 1.0 and seqs["S1"]["idsw"] == 0
    assert seqs["M1"]["idsw"] == 1 and seqs["M1"]["assa"] < 1.0
    md = (out / "report.md").read_text()
    assert "| S1 |" in md and "| Overall |" in md and "HOTA" in md and "100.00" in md
    assert (out / "tracking_per_scenario.png").stat().st_size > 1000
    assert data["detection"] is None


def test_eval_detection_and_all(tmp_path, capsys):
    _folders(tmp_path)
    rc = main(
        [
            "eval",
            "detection",
            "--gt",
            str(tmp_path / "gt"),
            "--pred",
            str(tmp_path / "pred"),
            "--out",
            str(tmp_path / "d"),
        ]
    )
    assert rc == 0
    det = json.loads((tmp_path / "d" / "report.json").read_text())["detection"]
    assert det["overall"]["ap50"] == 1.0 and det["overall"]["centre"]["f1"] == 1.0
    assert (tmp_path / "d" / "pr_curve.png").is_file()
    rc = main(
        [
            "eval",
            "all",
            "--gt",
            str(tmp_path / "gt" / "S1" / "gt" / "gt.txt"),
            "--pred",
            str(tmp_path / "pred" / "S1.txt"),
            "--out",
            str(tmp_path / "a"),
        ]
    )
    assert rc == 0
    data = json.loads((tmp_path / "a" / "report.json").read_text())
    assert data["sequences"] == ["S1"]
    assert data["classification"]["per_frame"]["macro_f1"] == 1.0
    assert (tmp_path / "a" / "confusion_per_track.png").is_file()


def test_bad_input_is_one_line_error_naming_file_and_line(tmp_path, capsys):
    _folders(tmp_path)
    gt_file = tmp_path / "gt" / "S1" / "gt" / "gt.txt"
    lines = gt_file.read_text().splitlines()
    lines[6] = "7,1,12,abc,20,15,1,1,1"
    gt_file.write_text("\n".join(lines) + "\n")
    rc = main(
        [
            "eval",
            "tracking",
            "--gt",
            str(tmp_path / "gt"),
            "--pred",
            str(tmp_path / "pred"),
            "--out",
            str(tmp_path / "o"),
        ]
    )
    err = capsys.readouterr().err.strip()
    assert rc == 1
    assert len(err.splitlines()) == 1
    assert f"{gt_file}:7:" in err and "malformed" in err
    rc = main(
        [
            "eval",
            "tracking",
            "--gt",
            str(tmp_path / "nothere"),
            "--pred",
            str(tmp_path / "pred"),
            "--out",
            str(tmp_path / "o"),
        ]
    )
    assert rc == 1 and "nothere: ground truth not found" in capsys.readouterr().err


def test_classification_needs_labels(tmp_path, capsys):
    write_mot_gt(_gt("S1"), tmp_path / "gt" / "S1")
    write_mot_pred(_gt("S1"), tmp_path / "p.txt", with_labels=False)
    rc = main(
        [
            "eval",
            "classification",
            "--gt",
            str(tmp_path / "gt" / "S1" / "gt" / "gt.txt"),
            "--pred",
            str(tmp_path / "p.txt"),
            "--out",
            str(tmp_path / "o"),
        ]
    )
    assert rc == 1 and "carry no class labels" in capsys.readouterr().err


def test_distance_edges_option(tmp_path, capsys):
    _folders(tmp_path)
    args = [
        "eval",
        "detection",
        "--gt",
        str(tmp_path / "gt"),
        "--pred",
        str(tmp_path / "pred"),
        "--out",
        str(tmp_path / "o"),
        "--no-plots",
    ]
    assert main([*args, "--distance-edges", "50", "20"]) == 1
    assert "--distance-edges: need increasing" in capsys.readouterr().err
    assert main([*args, "--distance-edges", "10", "20"]) == 0
    data = json.loads((tmp_path / "o" / "report.json").read_text())
    assert data["detection"]["settings"]["distance_edges_m"] == [10.0, 20.0]
