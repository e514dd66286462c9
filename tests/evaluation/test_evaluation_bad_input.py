"""Bad input to ``eyeinsky eval``: one-line errors naming the file/line or flag, no hang, no traceback."""

from __future__ import annotations

import json

import pytest

from app.cli import main
from app.errors import InputError
from evaluation.io import (
    MAX_FRAMES,
    read_mot_gt,
    read_mot_pred,
    read_seqinfo,
    read_tracks_jsonl,
)
from evaluation.sequences import EvalBox, Sequence
from evaluation.tracking import build_trackeval_data, evaluate_tracking

GT_ROW = "1,1,10,10,5,5,1,1,1\n"


def _write(tmp_path, name: str, text: str):
    path = tmp_path / name
    path.write_text(text)
    return path


def _jsonl(tmp_path, track: dict, frame: int = 0):
    row = {"frame": frame, "tracks": [{"id": 1, "box": [10, 10, 15, 15], "state": "confirmed", **track}]}
    return _write(tmp_path, "tracks.jsonl", json.dumps(row) + "\n")


# --- 1. huge frame numbers / seqLength are refused before anything is allocated


@pytest.mark.parametrize("frame", ["99999999999", "1e11", str(MAX_FRAMES + 1)])
def test_mot_gt_and_pred_refuse_a_frame_above_the_limit(tmp_path, frame):
    for reader, row in (
        (read_mot_gt, f"{frame},1,1,1,2,2,1,1,1\n"),
        (read_mot_pred, f"{frame},1,1,1,2,2,0.9\n"),
    ):
        path = _write(tmp_path, "f.txt", GT_ROW + row)
        with pytest.raises(InputError, match=r"f\.txt:2: frame .* above the limit"):
            reader(path)


def test_mot_frames_up_to_the_limit_still_read(tmp_path):
    path = _write(tmp_path, "p.txt", f"1e6,1,1,1,2,2,0.9\n{MAX_FRAMES},1,1,1,2,2,0.9\n")
    assert [b.frame for b in read_mot_pred(path).boxes] == [999_999, MAX_FRAMES - 1]


def test_jsonl_refuses_a_frame_above_the_limit(tmp_path):
    path = _jsonl(tmp_path, {}, frame=99999999999)
    with pytest.raises(InputError, match=r"tracks\.jsonl:1: frame 99999999999 is above the limit"):
        read_tracks_jsonl(path)
    assert read_tracks_jsonl(_jsonl(tmp_path, {}, frame=MAX_FRAMES - 1)).boxes[0].frame == MAX_FRAMES - 1


@pytest.mark.parametrize("length", ["99999999999", "-5"])
def test_seqinfo_refuses_a_seq_length_out_of_range(tmp_path, length):
    path = _write(tmp_path, "seqinfo.ini", f"[Sequence]\nname=s\nseqLength={length}\n")
    with pytest.raises(InputError, match=r"seqinfo\.ini: seqLength must be 0\.\.10000000"):
        read_seqinfo(path)


def test_eval_with_a_huge_seq_length_fails_fast_with_one_line(tmp_path, capsys):
    (tmp_path / "s" / "gt").mkdir(parents=True)
    gt = _write(tmp_path / "s" / "gt", "gt.txt", GT_ROW)
    _write(tmp_path / "s", "seqinfo.ini", "[Sequence]\nname=s\nseqLength=99999999999\n")
    pred = _write(tmp_path, "pred.txt", "1,1,10,10,5,5,0.9\n")
    rc = main(["eval", "tracking", "--gt", str(gt), "--pred", str(pred), "--out", str(tmp_path / "o")])
    err = capsys.readouterr().err.strip()
    assert rc == 1 and "\n" not in err and "seqLength" in err


# --- 2. huge track ids


@pytest.mark.parametrize("tid", ["1e300", "99999999999999999999"])
def test_mot_readers_refuse_an_id_outside_int64(tmp_path, tid):
    path = _write(tmp_path, "p.txt", f"1,{tid},10,10,5,5,0.9\n")
    with pytest.raises(InputError, match=r"p\.txt:1: id .* outside the signed 64-bit range"):
        read_mot_pred(path)
    path = _write(tmp_path, "g.txt", f"1,{tid},10,10,5,5,1,1,1\n")
    with pytest.raises(InputError, match=r"g\.txt:1: id"):
        read_mot_gt(path)


def test_mot_readers_refuse_a_fractional_id_instead_of_merging_tracks(tmp_path):
    # int() would turn 1.5 and 1.2 into one track 1.
    path = _write(tmp_path, "p.txt", "1,1.5,10,10,5,5,0.9\n2,1.2,12,10,5,5,0.9\n")
    with pytest.raises(InputError, match=r"p\.txt:1: id 1\.5 is not an integer"):
        read_mot_pred(path)
    path = _write(tmp_path, "g.txt", "1,2.5,10,10,5,5,1,1,1\n")
    with pytest.raises(InputError, match=r"g\.txt:1: id 2\.5 is not an integer"):
        read_mot_gt(path)
    ok = read_mot_pred(_write(tmp_path, "ok.txt", "1,3.0,10,10,5,5,0.9\n"))
    assert [b.track_id for b in ok.boxes] == [3]


def test_jsonl_refuses_an_id_outside_int64(tmp_path):
    with pytest.raises(InputError, match=r"tracks\.jsonl:1: track 'id' .* 64-bit"):
        read_tracks_jsonl(_jsonl(tmp_path, {"id": 99999999999999999999}))


def test_tracking_metrics_remap_ids_that_do_not_fit_numpy():
    # Sequences built in code skip the readers: the metrics must still not overflow.
    big = 10**20
    gt = Sequence("s", [EvalBox(f, big, (0, 0, 10, 10)) for f in range(3)], num_frames=3)
    pred = Sequence("s", [EvalBox(f, -big, (0, 0, 10, 10)) for f in range(3)])
    data = build_trackeval_data(gt, pred)
    assert data["num_gt_ids"] == 1 and [list(x) for x in data["tracker_ids"]] == [[0], [0], [0]]
    assert evaluate_tracking({"s": gt}, {"s": pred}).overall.hota == pytest.approx(1.0)


# --- 3. tracks.jsonl field types


@pytest.mark.parametrize(
    ("field", "value"),
    [("score", "abc"), ("score", [1]), ("score", True), ("state", ["confirmed"]), ("label", ["drone"])],
)
def test_jsonl_refuses_a_field_of_the_wrong_type(tmp_path, field, value):
    with pytest.raises(InputError, match=rf"tracks\.jsonl:1: track '{field}' must be"):
        read_tracks_jsonl(_jsonl(tmp_path, {field: value}))


def test_jsonl_refuses_a_nan_score_like_the_mot_reader(tmp_path):
    path = _write(
        tmp_path, "tracks.jsonl", '{"frame": 0, "tracks": [{"id": 1, "box": [1, 1, 5, 5], "score": NaN}]}\n'
    )
    with pytest.raises(InputError, match=r"tracks\.jsonl:1: track 'score' must be a finite number"):
        read_tracks_jsonl(path)


def test_jsonl_refuses_a_bad_detection_score(tmp_path):
    row = {"frame": 0, "detections": [{"box": [1, 1, 5, 5], "score": "abc"}]}
    path = _write(tmp_path, "tracks.jsonl", json.dumps(row) + "\n")
    with pytest.raises(InputError, match=r"tracks\.jsonl:1: detection 'score'"):
        read_tracks_jsonl(path, kind="detections")


def test_jsonl_good_fields_still_read(tmp_path):
    seq = read_tracks_jsonl(_jsonl(tmp_path, {"score": 0.7, "label": "Drone"}))
    assert seq.boxes[0].score == 0.7 and seq.boxes[0].label == "drone"


# --- 4. numeric flags of eyeinsky eval


@pytest.fixture
def pair(tmp_path):
    gt = _write(tmp_path, "gt.txt", GT_ROW)
    pred = _write(tmp_path, "pred.txt", "1,1,10,10,5,5,0.9\n")
    return ["--gt", str(gt), "--pred", str(pred), "--out", str(tmp_path / "o"), "--no-plots"]


@pytest.mark.parametrize(
    "flag",
    [
        ["--iou", "nan"],
        ["--iou", "2"],
        ["--iou", "inf"],
        ["--iou", "0"],
        ["--iou", "-1"],
        ["--centre-px", "-1"],
        ["--centre-px", "nan"],
        ["--centre-px", "0"],
        ["--min-score", "nan"],
        ["--min-score", "1.5"],
        ["--distance-edges", "nan"],
        ["--distance-edges", "25", "nan", "100"],
        ["--distance-edges", "25", "inf"],
        ["--distance-edges", "50", "25"],
    ],
)
def test_eval_refuses_a_bad_numeric_flag_in_one_line(pair, capsys, flag):
    rc = main(["eval", "detection", *pair, *flag])
    err = capsys.readouterr().err.strip()
    assert rc == 1
    assert err.startswith(f"eyeinsky eval: error: {flag[0]}:") and "\n" not in err


def test_eval_summary_names_the_iou_used(pair, capsys):
    assert main(["eval", "detection", *pair, "--iou", "0.3"]) == 0
    out = capsys.readouterr().out
    assert "F1@IoU0.3 " in out and "IoU0.5" not in out
