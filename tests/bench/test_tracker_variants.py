"""``bench.tracker_variants``: tracker settings compared on a folder of recordings (tracker replays of a
tiny hand-made recording)."""

import numpy as np

from bench.tracker_replay import Recording, save
from bench.tracker_variants import main, settings_of
from evaluation import EvalBox, Sequence
from perception.types import Detection, Homography

SIZE = (360, 360)


def _recording(n: int = 60) -> Recording:
    """A lone drone on a static camera, detected on every frame but every third."""
    gt, inputs = [], []
    for f in range(n):
        box = (200.0, 170.0, 220.0, 180.0)
        gt.append(EvalBox(frame=f, track_id=1, box=box))
        dets = [] if f % 3 == 2 else [Detection(np.array(box), 0.9)]
        inputs.append((dets, None if f == 0 else Homography(np.eye(3), "imu+flow", 1.0), f / 10, SIZE))
    seq = Sequence("S1", gt, num_frames=n, meta={"camera": "Stationary", "description": "hover"})
    return Recording("S1", inputs, gt=seq, detections=None, pred=Sequence("S1", [], num_frames=n))


def test_settings_split_on_semicolons_and_blanks_drop():
    assert settings_of("") == []
    assert settings_of("a=1; reentry.max_s=0 ;") == ["a=1", "reentry.max_s=0"]


def test_each_variant_is_a_row_and_the_moved_cells_are_listed(tmp_path, capsys):
    save({"S1": _recording()}, tmp_path / "rgb_imuflow_s0.pkl")
    save({"S1": _recording()}, tmp_path / "rgb_imuflow_s1.pkl")
    # Births only at 0.95 (the drone scores 0.9), and none from persistent low scores: HOTA 0.
    never = "new_track_thresh=0.95;births.persistent=false"
    argv = [str(tmp_path), "--variant", "", "--variant", never, "--changes"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    defaults = next(line for line in out.splitlines() if line.startswith("| (defaults)")).split("|")
    assert float(defaults[2]) > 60 and defaults[3].strip() == "0.0" and defaults[4].strip() == "-"
    assert f"| {never} | 0.00 | 0.0 | - | 0 |" in out
    assert f"{never} against (defaults): 2 cell(s) moved" in out
    assert "| rgb | S1 | 0 |" in out and "| rgb | S1 | 1 |" in out


def test_a_bad_setting_is_one_error_line_naming_the_key(tmp_path, capsys):
    save({"S1": _recording()}, tmp_path / "rgb_imuflow_s0.pkl")
    assert main([str(tmp_path), "--variant", "low_match_thresh=2"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and "low_match_thresh" in err and len(err.splitlines()) == 1
