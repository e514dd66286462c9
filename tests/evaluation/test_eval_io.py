"""Readers of MOT txt / tracks.jsonl / folder layouts, and their one-line errors."""

from __future__ import annotations

import json

import pytest

from app.errors import InputError
from evaluation.io import (
    load_pairs,
    read_mot_gt,
    read_mot_pred,
    read_tracks_jsonl,
    write_mot_gt,
    write_mot_pred,
)
from evaluation.sequences import EvalBox, Sequence


def _write(path, text):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_read_mot_gt_converts_frames_boxes_classes_and_drops_ignore_rows(tmp_path):
    p = _write(
        tmp_path / "S1" / "gt" / "gt.txt", "1,1,10,20,5,6,1,1,1\n2,1,11,20,5,6,1,2,0.5\n3,2,0,0,4,4,0,1,1\n"
    )
    _write(tmp_path / "S1" / "seqinfo.ini", "[Sequence]\nname=S1\nseqLength=10\n")
    s = read_mot_gt(p)
    assert s.name == "S1" and s.num_frames == 10
    assert [(b.frame, b.track_id, b.box, b.label) for b in s.boxes] == [
        (0, 1, (10.0, 20.0, 15.0, 26.0), "drone"),
        (1, 1, (11.0, 20.0, 16.0, 26.0), "bird"),
    ]
    assert s.boxes[1].visibility == 0.5


@pytest.mark.parametrize(
    ("text", "lineno", "words"),
    [
        ("1,1,10,20,5,6,1,1,1\n1,2,x,20,5,6,1,1,1\n", 2, "non-numeric"),
        ("1,1,10,20,5,6,1,1,1\n\n1,2,10,20\n", 3, "need >= 6 fields"),
        ("0,1,10,20,5,6,1,1,1\n", 1, "1-based"),
        ("1,1,10,20,-5,6,1,1,1\n", 1, "negative"),
        ("1,1,10,20,5,6,1,1,1\n1,1,30,20,5,6,1,1,1\n", 2, "appears twice"),
    ],
)
def test_malformed_gt_line_names_file_and_line(tmp_path, text, lineno, words):
    p = _write(tmp_path / "gt.txt", text)
    with pytest.raises(InputError) as exc:
        read_mot_gt(p)
    msg = str(exc.value)
    assert msg.startswith(f"{p}:{lineno}:") and words in msg and "\n" not in msg


def test_missing_file_is_an_input_error(tmp_path):
    with pytest.raises(InputError, match="file not found"):
        read_mot_gt(tmp_path / "nope.txt")
    with pytest.raises(InputError, match="predictions not found"):
        load_pairs(_write(tmp_path / "gt.txt", "1,1,0,0,2,2,1,1,1\n"), tmp_path / "missing.txt")


def test_read_mot_pred_with_optional_class_name(tmp_path):
    p = _write(tmp_path / "p.txt", "1,3,10,20,5,6,0.75,-1,-1,-1,Drone\n2,3,10,20,5,6,0.5,-1,-1,-1\n")
    s = read_mot_pred(p)
    assert [(b.frame, b.track_id, b.score, b.label) for b in s.boxes] == [
        (0, 3, 0.75, "drone"),
        (1, 3, 0.5, None),
    ]
    # Detections may all carry id -1.
    d = _write(tmp_path / "d.txt", "1,-1,10,20,5,6,0.7,-1,-1,-1\n1,-1,30,20,5,6,0.6,-1,-1,-1\n")
    assert len(read_mot_pred(d).boxes) == 2


def test_read_tracks_jsonl_layout_of_serialize(tmp_path):
    rows = [
        {
            "frame": 0,
            "tracks": [
                {"id": 1, "box": [1, 2, 11, 12], "score": 0.9, "state": "confirmed", "label": "drone"},
                {"id": 2, "box": [5, 5, 9, 9], "score": 0.3, "state": "tentative", "label": "unknown"},
            ],
            "detections": [{"box": [1, 2, 11, 12], "score": 0.95, "class_id": 1}],
        },
        {"frame": 1, "tracks": [], "detections": []},
    ]
    p = _write(tmp_path / "S1" / "tracks.jsonl", "\n".join(json.dumps(r) for r in rows) + "\n")
    t = read_tracks_jsonl(p)
    assert t.name == "S1"
    assert [(b.frame, b.track_id, b.box, b.label) for b in t.boxes] == [
        (0, 1, (1.0, 2.0, 11.0, 12.0), "drone")
    ]
    d = read_tracks_jsonl(p, kind="detections")
    assert [(b.score, b.label) for b in d.boxes] == [(0.95, "bird")]
    bad = _write(tmp_path / "bad.jsonl", json.dumps(rows[0]) + "\n{not json\n")
    with pytest.raises(InputError, match=r"bad.jsonl:2: invalid JSON"):
        read_tracks_jsonl(bad)
    nobox = _write(tmp_path / "nobox.jsonl", '{"frame": 0, "tracks": [{"id": 1}]}\n')
    with pytest.raises(InputError, match=r"nobox.jsonl:1: track without a 4-number 'box'"):
        read_tracks_jsonl(nobox)


def test_mot_round_trip(tmp_path):
    seq = Sequence(
        "X1",
        [
            EvalBox(0, 1, (1.5, 2.0, 11.5, 12.0), label="helicopter"),
            EvalBox(3, 2, (5.0, 5.0, 9.0, 10.0), label="airplane"),
        ],
        num_frames=5,
    )
    g = read_mot_gt(write_mot_gt(seq, tmp_path / "X1"))
    assert g.name == "X1" and g.num_frames == 5
    assert [(b.frame, b.track_id, b.box, b.label) for b in g.boxes] == [
        (b.frame, b.track_id, b.box, b.label) for b in seq.boxes
    ]
    p = read_mot_pred(write_mot_pred(seq, tmp_path / "p" / "X1.txt"))
    assert [b.label for b in p.boxes] == ["helicopter", "airplane"]


def test_folder_mode_matches_sequences_by_name(tmp_path):
    for name in ("A", "B"):
        write_mot_gt(
            Sequence(name, [EvalBox(0, 1, (0, 0, 4, 4), label="drone")], num_frames=2), tmp_path / "gt" / name
        )
    write_mot_pred(Sequence("A", [EvalBox(0, 9, (0, 0, 4, 4))]), tmp_path / "pred" / "A.txt")
    _write(
        tmp_path / "pred" / "B" / "tracks.jsonl", '{"frame": 1, "tracks": [{"id": 4, "box": [0, 0, 4, 4]}]}\n'
    )
    gts, preds = load_pairs(tmp_path / "gt", tmp_path / "pred")
    assert sorted(gts) == sorted(preds) == ["A", "B"]
    assert preds["A"].boxes[0].track_id == 9 and preds["B"].boxes[0].frame == 1
    (tmp_path / "pred" / "B" / "tracks.jsonl").unlink()
    with pytest.raises(InputError, match=r"no predictions for 1 sequence\(s\): B"):
        load_pairs(tmp_path / "gt", tmp_path / "pred")
    _, preds = load_pairs(tmp_path / "gt", tmp_path / "pred", allow_missing=True)
    assert preds["B"].boxes == []


def test_jsonl_keeps_only_reported_tracks_like_mot_txt(tmp_path):
    row = {
        "frame": 4,
        "tracks": [
            {"id": 1, "box": [0, 0, 5, 5], "state": "confirmed", "time_since_update": 0},
            {"id": 2, "box": [9, 9, 15, 15], "state": "confirmed", "time_since_update": 2},
            {"id": 3, "box": [20, 20, 25, 25], "state": "lost", "time_since_update": 1},
        ],
    }
    p = _write(tmp_path / "t.jsonl", json.dumps(row) + "\n")
    assert [b.track_id for b in read_tracks_jsonl(p).boxes] == [1]
    assert [b.track_id for b in read_tracks_jsonl(p, states=None).boxes] == [1, 2, 3]


@pytest.mark.parametrize(
    "sidecar",
    [
        {
            "scenario": {"description": "far away", "camera": "Stationary", "drones": 2},
            "objects": [{"frame": 0, "id": 1, "class": "drone", "distance_m": 61.5}],
        },
        {
            "scenario": {"description": "far away", "camera": "Stationary", "drones": 2},
            "frames": [{"index": 0, "objects": [{"track_id": 1, "distance_m": 61.5}]}],
        },
    ],
)
def test_gt_json_sidecar_gives_meta_and_distances(tmp_path, sidecar):
    _write(tmp_path / "S6" / "gt" / "gt.txt", "1,1,10,20,5,6,1,1,1\n2,1,11,20,5,6,1,1,1\n")
    _write(tmp_path / "S6" / "gt.json", json.dumps(sidecar))
    s = read_mot_gt(tmp_path / "S6" / "gt" / "gt.txt")
    assert s.meta == {"description": "far away", "camera": "Stationary", "drones": 2}
    assert [b.distance_m for b in s.boxes] == [61.5, None]
    _write(tmp_path / "S6" / "gt.json", "{broken")
    with pytest.raises(InputError, match=r"S6/gt.json: invalid JSON sidecar"):
        read_mot_gt(tmp_path / "S6" / "gt" / "gt.txt")


def test_files_sink_outputs_read_back_identically(tmp_path):
    """tracks.jsonl and mot.txt written by the pipeline's FilesSink give the same predictions."""
    import numpy as np

    from app.sinks.base import RunContext
    from app.sinks.files_sink import FilesSink
    from perception.types import CameraIntrinsics, Frame, FrameResult, Homography, Track, TrackState

    intr = CameraIntrinsics.from_hfov(64, 48, 0.6)
    sink = FilesSink(jsonl=True, mot=True)
    sink.open(RunContext(out_dir=tmp_path / "S1", modality="rgb", intrinsics=intr, fps=10.0))
    for seq in range(5):
        frame = Frame(np.zeros((48, 64, 3), np.uint8), seq / 10.0, seq, "rgb", intr)
        tracks = [
            Track(1, np.array([2.0 + seq, 3.0, 12.5 + seq, 11.0]), 0.81, TrackState.CONFIRMED, label="drone"),
            Track(2, np.array([30.0, 30.0, 40.0, 38.0]), 0.4, TrackState.TENTATIVE),
            Track(3, np.array([20.0, 5.0, 26.0, 9.0]), 0.7, TrackState.CONFIRMED, time_since_update=seq % 2),
        ]
        sink.write(FrameResult(frame=frame, tracks=tracks, detections=[], homography=Homography.identity()))
    sink.close()
    from_jsonl = read_tracks_jsonl(tmp_path / "S1" / "tracks.jsonl")
    from_mot = read_mot_pred(tmp_path / "S1" / "mot.txt")

    def key(s):
        return sorted(
            (b.frame, b.track_id, tuple(round(v, 2) for v in b.box), round(b.score, 3), b.label)
            for b in s.boxes
        )

    assert key(from_jsonl) == key(from_mot)
    assert len(from_jsonl.boxes) == 5 + 3  # track 1 every frame, track 3 on the frames it was updated
    assert from_jsonl.boxes[0].frame == 0 and from_mot.boxes[0].frame == 0
