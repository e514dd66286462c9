"""``eyeinsky bench report``: RESULTS.md and plots from the benchmarks' JSON, the same bytes every time."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import cv2

from app.cli import main
from bench import report

ROOT = Path(__file__).resolve().parents[2]


def _inputs(folder: Path) -> None:
    folder.mkdir(parents=True, exist_ok=True)
    head = {"machine": "test CPU", "load": "load average 0.1", "date": "2026-12-23 20:00 UTC"}
    curve = {"recall": [i / 100 for i in range(101)], "precision": [1 - i / 200 for i in range(101)]}
    overall = {
        "Recall": 0.8, "Precision": 0.9, "F1": 0.85, "AP50": 0.82, "HOTA": 61.234, "DetA": 57.1,
        "AssA": 65.3, "Frag": 3, "IDSW": 2, "IDs": 40,
    }  # fmt: skip
    acc = {
        **head,
        "scenarios": ["S1", "M2"],
        "duration_s": 8.0,
        "seed": 0,
        "results": {
            "rgb": {"overall": overall, "per_sequence": {"S1": 70.5, "M2": 52.25}, "pr_curve": curve},
            "thermal": {"overall": {**overall, "HOTA": 51.3}, "per_sequence": {"S1": 60.0, "M2": 42.0}},
        },
    }
    stage = {"mean": 4.0, "p50": 3.9, "p99": 7.5}
    stages = {
        **head,
        "scenario": "M2",
        "modality": "rgb",
        "results": [
            {
                "size": "360x360", "frames": 150, "fps_median": 48.6, "fps_wall": 40.1,
                "latency_p50_ms": 20.6,
                "latency_p99_ms": 31.7, "cpu_ms_per_frame": 35.0, "cpu_steal": 0.01,
                "stages_ms": {"egomotion": stage, "detect": {**stage, "mean": 15.5}, "track": stage},
            }
        ],
    }  # fmt: skip
    row = {k: 1.0 for k in ("Recall", "Precision", "F1", "AP50", "DetA", "AssA", "cls macro-F1/track")}
    real = {
        **head,
        "duration_s": 3.0,
        "rows": [
            {"sensor": "IR", "class": "all", "clips": 51, "frames": 4000, **row, "HOTA": 65.98, "IDF1": 85.4,
             "IDSW": 3, "IDs": 58, "GT IDs": 55, "cls acc/track": 0.91},
        ],
    }  # fmt: skip
    for name, data in (("accuracy", acc), ("stages", stages), ("real", real)):
        (folder / f"{name}.json").write_text(json.dumps(data))


def _snapshot(folder: Path, md: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in [md, *sorted(folder.glob("*.png"))]}


def test_report_renders_tables_plots_and_readme_block(tmp_path: Path) -> None:
    res, md, readme = tmp_path / "results", tmp_path / "RESULTS.md", tmp_path / "README.md"
    _inputs(res)
    readme.write_text(f"# x\n\n{report.BEGIN}\nold\n{report.END}\n\nafter\n")
    acc = json.loads((res / "accuracy.json").read_text())
    part = {**acc, "date": "2026-12-24 08:00 UTC", "results": {"pseudo_ir": acc["results"]["thermal"]}}
    (res / "accuracy-pseudo.json").write_text(json.dumps(part))  # a second run, merged by modality
    report.render(res, md, readme)
    text = md.read_text()
    assert "- pseudo-IR: `eyeinsky bench accuracy --duration 8` — test CPU; 2026-12-24 08:00 UTC" in text
    assert "| sim suite, pseudo-IR (2 scenarios, 8 s each) | HOTA 51.30" in readme.read_text()
    assert "| RGB | 61.23 | 57.10 | 65.30 | 2 | 40 |" in text  # fixed decimals, ints as ints
    assert "| M2 | 52.25 | 42.00 |" in text
    assert "| 360x360 | detect | 15.50 | 3.90 | 7.50 |" in text
    assert "test CPU; 2026-12-23 20:00 UTC; load average 0.1 at the end of the run." in text
    r = readme.read_text()
    assert "old" not in r and r.endswith("after\n") and "HOTA 65.98" in r and "48.6 fps median" in r
    for name, (w, h) in {"hota_per_scenario.png": (900, 320), "pr_curves.png": (450, 360)}.items():
        img = cv2.imread(str(res / name))
        assert img is not None and img.shape[:2] == (h, w)
        assert img.std() > 5  # something is drawn
    assert b"Software" not in (res / "pr_curves.png").read_bytes()  # no version stamp in the file


def test_regeneration_changes_no_byte(tmp_path: Path) -> None:
    a, b = tmp_path / "a", tmp_path / "b"
    _inputs(a)
    shutil.copytree(a, b)
    report.render(a, tmp_path / "a.md", None)
    first = _snapshot(a, tmp_path / "a.md")
    report.render(a, tmp_path / "a.md", None)  # again in place (PNGs overwritten)
    assert _snapshot(a, tmp_path / "a.md") == first
    report.render(b, tmp_path / "b.md", None)  # another folder, another process state
    second = _snapshot(b, tmp_path / "b.md")
    assert {k.replace("b.md", "a.md"): v for k, v in second.items()} == first


def test_the_committed_report_is_what_the_committed_json_gives(tmp_path: Path) -> None:
    """docs/RESULTS.md and its plots are generated, never edited: regenerating them changes nothing."""
    res = tmp_path / "results"
    shutil.copytree(ROOT / "docs" / "results", res)
    for p in res.glob("*.png"):
        p.unlink()
    assert main(["bench", "report", "--results", str(res), "--out", str(tmp_path / "RESULTS.md")]) == 0
    assert (tmp_path / "RESULTS.md").read_text() == (ROOT / "docs" / "RESULTS.md").read_text()
    for p in sorted((ROOT / "docs" / "results").glob("*.png")):
        assert (res / p.name).read_bytes() == p.read_bytes(), p.name
