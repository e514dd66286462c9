"""``bench.id_switches``: the switches it finds are the ones trackeval's CLEAR counts, frame by frame,
and its command line replays a recording and prints them."""

from __future__ import annotations

import numpy as np

from bench.id_switches import locate, main
from bench.tracker_replay import Recording, save
from evaluation import EvalBox, Sequence, evaluate_tracking
from perception.types import Detection


def _seq(name: str, rows: list[tuple[int, int, float, float]]) -> Sequence:
    """Boxes 20x10 px at (frame, id, x, y)."""
    return Sequence(name, [EvalBox(f, i, (x, y, x + 20, y + 10)) for f, i, x, y in rows], num_frames=12)


def _idsw(gt: Sequence, pred: Sequence) -> int:
    return evaluate_tracking({gt.name: gt}, {gt.name: pred}).per_sequence[gt.name].idsw


def test_a_swap_of_two_tracks_is_two_switches_in_the_frame_it_happens():
    gt = _seq("X", [(f, i, 50.0 * i, 100.0) for f in range(12) for i in (1, 2)])
    pred = _seq(
        "X", [(f, (i if f < 6 else 3 - i) + 10, 50.0 * i + 1, 100.0) for f in range(12) for i in (1, 2)]
    )
    found = locate(gt, pred)
    assert [(s.frame, s.truth, s.before, s.after) for s in found] == [(6, 1, 11, 12), (6, 2, 12, 11)]
    assert all(s.before_still_reported for s in found)  # each old track went on the other object
    assert len(found) == _idsw(gt, pred) == 2


def test_a_new_id_after_a_gap_is_a_switch_and_a_pair_that_continues_is_kept():
    gt = _seq("G", [(f, 1, 100.0, 100.0) for f in range(12)])
    # Track 5 until frame 3, nothing on frames 4-6, track 6 from frame 7 on. On frame 9 a second track
    # fits the truth better, but the continuing pair is kept: no switch there.
    rows = [(f, 5, 100.0, 100.0) for f in range(4)] + [(f, 6, 103.0, 100.0) for f in range(7, 12)]
    rows.append((9, 7, 100.0, 100.0))
    pred = _seq("G", rows)
    found = locate(gt, pred)
    assert [(s.frame, s.before, s.before_frame, s.after, s.before_still_reported) for s in found] == [
        (7, 5, 3, 6, False)
    ]
    assert len(found) == _idsw(gt, pred) == 1


def test_each_switch_says_whether_its_truth_met_another_left_the_view_or_stayed_in_it():
    """Four truths: 1 and 2 cross (their boxes coincide on frame 5, and neither track is reported on
    frames 5-6) and the tracks swap after; 3 leaves the view on frames 4-7 and comes back under a new
    ID; and 4 stays in view, far from everyone, and its track is replaced on frame 8."""
    gt_rows = [(f, 1, 40.0 + 10 * f, 100.0) for f in range(12)]
    gt_rows += [(f, 2, 150.0 - 12 * f if f <= 5 else 90.0 - 10 * (f - 5), 100.0) for f in range(12)]
    gt_rows += [(f, 3, 300.0, 300.0) for f in range(12) if not 4 <= f <= 7]
    gt_rows += [(f, 4, 500.0, 400.0) for f in range(12)]
    gt = _seq("C", gt_rows)
    rows = []
    for f, i, x, y in gt_rows:
        if i in (1, 2) and 5 <= f <= 6:
            continue  # one box for the pair: neither track is reported
        if i in (1, 2):
            rows.append((f, i + 10 if f < 5 else 13 - i, x, y))  # 11 <-> 12 after the meeting
        elif i == 3:
            rows.append((f, 13 if f < 4 else 14, x, y))
        else:
            rows.append((f, 15 if f < 8 else 16, x, y))
    found = locate(gt, _seq("C", rows))
    causes = {s.truth: (s.cause, s.met, s.unseen) for s in found}
    assert causes == {
        1: ("met", 2, 0),
        2: ("met", 1, 0),
        3: ("out of view", None, 4),
        4: ("in view", None, 0),
    }


def test_the_command_replays_a_recording_and_prints_each_switch(tmp_path, capsys):
    """One hovering drone, missed for 6 s (past every buffer): it comes back under a new ID."""
    box, n = (170.0, 100.0, 190.0, 110.0), 100
    gt, inputs = [], []
    for f in range(n):
        gt.append(EvalBox(frame=f, track_id=1, box=box))
        inputs.append(([] if 20 <= f < 80 else [Detection(np.array(box), 0.9)], None, f / 10, (360, 360)))
    seq = Sequence("M1", gt, num_frames=n)
    rec = Recording("M1", inputs, gt=seq, detections=None, pred=Sequence("M1", [], num_frames=n))
    save({"M1": rec}, tmp_path / "rec.pkl")
    assert main([str(tmp_path / "rec.pkl"), "--scenarios", "M1"]) == 0
    out = capsys.readouterr().out
    assert out.splitlines()[0] == "M1: 1 ID switch(es)"
    # The new track is reported from its confirmation, on the second frame back.
    assert "frame 81: truth 1 track 1 (last frame 19) -> 2; track 1 not reported" in out
    assert out.splitlines()[1].endswith("; in view")  # missed, not gone: the truth stayed in the frame
    assert out.splitlines()[-1] == "by cause: met 0, out of view 0, in view 1"
    assert main([str(tmp_path / "rec.pkl"), "--scenarios", "M9"]) == 1
    assert "no scenario ['M9']" in capsys.readouterr().err
    assert main([str(tmp_path / "rec.pkl"), "--set", "no_such_setting=1"]) == 1
    assert "error: tracker: no_such_setting" in capsys.readouterr().err
