"""``bench.tracker_variants``: tracker settings compared on a folder of recordings (tracker replays of a
tiny hand-made recording)."""

import pytest

from bench.tracker_replay import save
from bench.tracker_variants import main, settings_of
from common.argtypes import seed_list
from tests.bench.hover_recording import hover_recording


def test_settings_split_on_semicolons_and_blanks_drop():
    assert settings_of("") == []
    assert settings_of("a=1; reentry.max_s=0 ;") == ["a=1", "reentry.max_s=0"]


def test_each_variant_is_a_row_and_the_moved_cells_are_listed(tmp_path, capsys):
    save({"S1": hover_recording()}, tmp_path / "rgb_imuflow_s0.pkl")
    save({"S1": hover_recording()}, tmp_path / "rgb_imuflow_s1.pkl")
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
    save({"S1": hover_recording()}, tmp_path / "rgb_imuflow_s0.pkl")
    assert main([str(tmp_path), "--variant", "low_match_thresh=2"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error:") and "low_match_thresh" in err and len(err.splitlines()) == 1


def test_seeds_are_a_list_or_a_range_and_a_bad_one_is_a_usage_error(tmp_path, capsys):
    assert seed_list("1065-1067,1070") == [1065, 1066, 1067, 1070]
    save({"S1": hover_recording()}, tmp_path / "rgb_imuflow_s0.pkl")
    save({"S1": hover_recording()}, tmp_path / "rgb_imuflow_s1.pkl")
    assert main([str(tmp_path), "--seeds", "1"]) == 0
    assert "| (defaults) |" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:
        main([str(tmp_path), "--seeds", "10-x"])
    assert exc.value.code == 2 and "--seeds" in capsys.readouterr().err
