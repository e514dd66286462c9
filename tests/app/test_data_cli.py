"""``eyeinsky data split|to-mot`` on a small fake copy of the real-footage dataset layout."""

from __future__ import annotations

import json

import pytest

from app.cli import main
from app.errors import InputError
from evaluation import real_footage as rf
from evaluation.io import read_mot_gt


@pytest.fixture
def fake_root(tmp_path, manifest_header):
    root = tmp_path / "ds"
    rows = []
    for cls in ("DRONE", "BIRD"):
        for k in range(1, 4):
            name = f"IR_{cls}_{k:03d}"
            rows.append(f"{name},IR,{cls},320,256,30.0,12,12,2,0,0,0,0,{'CLOSE' if k == 1 else 'DISTANT'},\n")
            lab = root / "labels" / "IR" / f"{name}.csv"
            lab.parent.mkdir(parents=True, exist_ok=True)
            lines = ["frame,class,x,y,w,h,uid"]
            for f in range(1, 11):
                lines.append(f"{f},{cls},{10 + 2 * f},{40},12,9,")
                if f >= 4:  # a second object appearing later, far away from the first
                    lines.append(f"{f},{cls},{200 - f},{150},8,6,")
            lab.write_text("\n".join(lines) + "\n")
    (root / "manifest.csv").write_text(manifest_header + "".join(rows))
    return root


def test_data_split_prints_and_writes_the_loader_split(fake_root, tmp_path, capsys):
    root = fake_root
    out = tmp_path / "split.json"
    assert main(["data", "split", "--root", str(root), "--out", str(out), "--list"]) == 0
    text = capsys.readouterr().out
    train, val = rf.split_clips(rf.read_manifest(root))
    data = json.loads(out.read_text())
    assert data["val"] == [c.name for c in val] and data["train"] == [c.name for c in train]
    assert len(val) == 2 and f"val {val[0].name}" in text
    assert "IR     drone          2     1" in text


def test_data_to_mot_writes_gt_that_evaluates_perfectly_against_itself(fake_root, tmp_path, capsys):
    root = fake_root
    out = tmp_path / "mot"
    assert main(["data", "to-mot", "--root", str(root), "--out", str(out), "--split", "val"]) == 0
    _, val = rf.split_clips(rf.read_manifest(root))
    assert sorted(p.name for p in out.iterdir()) == sorted(c.name for c in val)
    clip = val[0]
    seq = read_mot_gt(out / clip.name / "gt" / "gt.txt")
    assert seq.num_frames == 12 and seq.name == clip.name
    assert len(seq.boxes) == 10 + 7 and seq.track_ids == {1, 2}  # two derived identities
    assert {b.label for b in seq.boxes} == {clip.cls}
    assert seq.meta["distance_bin"] == clip.distance_bin and seq.meta["split"] == "val"
    # The clips evaluate with the same commands as the sim suite.
    pred = tmp_path / "pred"
    pred.mkdir()
    for c in val:
        (pred / f"{c.name}.txt").write_text((out / c.name / "gt" / "gt.txt").read_text())
    assert (
        main(
            [
                "eval",
                "tracking",
                "--gt",
                str(out),
                "--pred",
                str(pred),
                "--out",
                str(tmp_path / "r"),
                "--no-plots",
            ]
        )
        == 0
    )
    rep = json.loads((tmp_path / "r" / "report.json").read_text())
    assert rep["tracking"]["overall"]["hota"] == 1.0 and rep["tracking"]["overall"]["ids"] == 4


def test_data_missing_manifest_is_one_line_error(tmp_path, capsys):
    assert main(["data", "split", "--root", str(tmp_path / "none")]) == 1
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "manifest.csv: dataset manifest not found" in err


def test_a_binary_manifest_or_label_file_is_one_line_error(fake_root, tmp_path, capsys):
    root = fake_root
    clip = rf.read_manifest(root)[0]
    clip.label_path.write_bytes(bytes(range(128, 256)) * 4)
    with pytest.raises(InputError, match="not a CSV file"):
        rf.read_labels(clip)
    (root / "manifest.csv").write_bytes(b"\xff\xfe" + bytes(range(128, 256)))
    assert main(["data", "split", "--root", str(root)]) == 1
    err = capsys.readouterr().err.strip()
    assert "manifest.csv: not a CSV file" in err and err.count("\n") == 0


def test_real_clip_sequences_library_matches_the_command(fake_root, tmp_path, capsys):
    from evaluation.real_clips import real_clip_sequences

    root = fake_root
    seqs = real_clip_sequences("val", root=root)
    _, val = rf.split_clips(rf.read_manifest(root))
    assert sorted(seqs) == sorted(c.name for c in val)
    assert main(["data", "to-mot", "--root", str(root), "--out", str(tmp_path / "m"), "--split", "val"]) == 0
    for name, s in seqs.items():
        disk = read_mot_gt(tmp_path / "m" / name / "gt" / "gt.txt")
        assert [(b.frame, b.track_id, b.label) for b in disk.boxes] == [
            (b.frame, b.track_id, b.label) for b in sorted(s.boxes, key=lambda b: (b.frame, b.track_id))
        ]
        assert disk.meta["description"] == s.meta["description"]
    assert len(real_clip_sequences("all", sensor="IR", root=root, limit=4)) == 4
