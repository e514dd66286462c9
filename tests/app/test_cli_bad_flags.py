"""Numeric flags refuse NaN, inf and out-of-range values at parse time, and the file system's
refusals are one line: what the CLI prints for bad input outside `eyeinsky run`."""

from __future__ import annotations

import pytest

from app.cli import main


@pytest.mark.parametrize(
    "argv",
    [
        ["bench", "accuracy", "--duration", "nan"],
        ["bench", "accuracy", "--duration", "-1"],
        ["bench", "ablation", "--fps", "inf"],
        ["bench", "stages", "--frames", "0"],
        ["bench", "real", "--limit", "-1"],
        ["listen", "--timeout", "nan"],
        ["listen", "--query-timeout", "inf", "--query", "eyeinsky/**"],
        ["data", "to-mot", "--limit", "-1", "--out", "x"],
        ["data", "to-mot", "--max-jump", "nan", "--out", "x"],
        ["data", "split", "--val-fraction", "nan"],
    ],
)
def test_a_bad_number_is_a_usage_error_naming_the_flag(argv, capsys):
    with pytest.raises(SystemExit) as ei:
        main(argv)
    assert ei.value.code == 2
    err = capsys.readouterr().err
    flag = next(a for a in argv if a.startswith("--"))
    assert f"argument {flag}" in err and "Traceback" not in err


def test_an_output_path_the_file_system_refuses_is_one_line(tmp_path, capsys):
    blocker = tmp_path / "afile"
    blocker.write_text("x")
    gt = tmp_path / "gt.txt"
    gt.write_text("1,1,10,10,5,5,1,1,1\n")
    code = main(["eval", "tracking", "--gt", str(gt), "--pred", str(gt), "--out", str(blocker / "sub")])
    err = capsys.readouterr().err.strip()
    assert code == 1 and err.startswith("eyeinsky eval: error: ") and err.count("\n") == 0
    assert "afile" in err
