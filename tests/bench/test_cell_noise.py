"""``bench.cell_noise``: the per-cell HOTA comparison of the ego-motion floor, against replays whose
homographies carry extra sub-pixel noise (tracker replays of tiny hand-made recordings)."""

import numpy as np
import pytest

from bench.cell_noise import Cell, main, measure, summary
from bench.tracker_replay import jittered, save
from tests.bench.hover_recording import hover_recording


def test_jitter_moves_each_homography_by_a_seeded_translation_and_nothing_else():
    rec = {"S1": hover_recording(400)}
    a, b, c = jittered(rec, 0.5, 0)["S1"], jittered(rec, 0.5, 0)["S1"], jittered(rec, 0.5, 1)["S1"]
    assert a.inputs[0][1] is None  # a frame without a homography keeps none
    shifts = np.array([H.matrix[:2, 2] for _, H, _, _ in a.inputs[1:]])
    assert np.allclose([H.matrix[:2, :2] for _, H, _, _ in a.inputs[1:]], np.eye(2))
    assert 0.45 < shifts.std() < 0.55 and abs(shifts.mean()) < 0.06
    assert np.array_equal(shifts, [H.matrix[:2, 2] for _, H, _, _ in b.inputs[1:]])  # same seed
    assert not np.array_equal(shifts, [H.matrix[:2, 2] for _, H, _, _ in c.inputs[1:]])
    assert [d for d, *_ in a.inputs] == [d for d, *_ in rec["S1"].inputs]  # detections untouched
    assert rec["S1"].inputs[1][1].matrix[0, 2] == 0.0  # the original is not modified


def test_sub_pixel_noise_leaves_a_steady_track_alone_and_a_gross_one_is_counted(tmp_path):
    save({"S1": hover_recording()}, tmp_path / "S_imuflow_s0.pkl")
    cells = measure([tmp_path / "S_imuflow_s0.pkl"], sigma_px=0.2, draws=2)
    assert len(cells) == 1 and not cells[0].moving
    h = cells[0].hota
    assert h["imu+flow"] > 60 and h["jitter 0"] == h["imu+flow"] == h["jitter 1"] == h["none"]
    data, md = summary(cells, 2)
    assert all(not c["under"] for c in data["comparisons"].values())
    # Homographies off by 30 px a frame carry the coasting track away from its drone on every miss.
    cells = measure([tmp_path / "S_imuflow_s0.pkl"], sigma_px=30.0, draws=1)
    data, md = summary(cells, 1)
    assert cells[0].hota["jitter 0"] < 0.98 * cells[0].hota["imu+flow"]
    under = data["comparisons"]["jitter 0 / imu+flow"]["under"]
    assert [u[:2] for u in under] == [("S_imuflow_s0.pkl", "S1")]
    assert "jitter 0 / imu+flow: S1 S_imuflow_s0.pkl" in md
    assert "| jitter 0 / imu+flow | 0 / 0 | 0 | - | 1 / 1 |" in md


def test_a_scenario_lost_entirely_without_compensation_keeps_the_group_ratio_bounded():
    """A cell whose uncompensated HOTA is 0 counts as a gain; the group's ratio is that of its mean
    HOTA (70 / 35 here), where a mean of the cells' ratios would be unbounded."""
    cells = [
        Cell("M_imuflow_s0.pkl", "M3", True, {"imu+flow": 55.0, "none": 0.0, "jitter 0": 55.0}),
        Cell("M_imuflow_s0.pkl", "M1", True, {"imu+flow": 85.0, "none": 70.0, "jitter 0": 85.0}),
    ]
    data, md = summary(cells, 1)
    assert not data["comparisons"]["imu+flow / none"]["under"]
    assert "| imu+flow / none | 0 / 2 | 2 | 2.00 | 0 / 0 | 0 | - |" in md


def test_a_folder_without_recordings_is_one_error_line(tmp_path, capsys):
    assert main([str(tmp_path)]) == 2
    err = capsys.readouterr().err
    assert err.startswith("error: no *_imuflow_s*.pkl recordings") and len(err.splitlines()) == 1


def test_bench_ablation_prints_the_noise_count_beside_the_floor(tmp_path):
    from bench.ablation import run_replays

    save({"S1": hover_recording()}, tmp_path / "S_imuflow_s0.pkl")
    data, md = run_replays(tmp_path)
    assert data["cells_under_floor"] == 0 and "noise_cells_under_floor" not in data
    assert "0 of 1 cells under 0.98" in md and "own noise" not in md
    data, md = run_replays(tmp_path, noise_px=0.2)
    assert data["noise_cells_under_floor"] == 0
    data, md = run_replays(tmp_path, noise_px=30.0)
    assert data["noise_cells_under_floor"] == 1
    assert "with only 30 px of random translation added to each frame's homography, 1 of 1 cells" in md


def test_the_noise_count_from_the_command_line(tmp_path, capsys):
    from app.cli import main as cli

    save({"S1": hover_recording()}, tmp_path / "S_imuflow_s0.pkl")
    args = [
        "bench",
        "ablation",
        "--recordings",
        str(tmp_path),
        "--noise-px",
        "30",
        "--out",
        str(tmp_path / "o"),
    ]
    assert cli(args) == 0
    assert "30 px of random translation" in capsys.readouterr().out
    with pytest.raises(SystemExit) as exc:  # argparse: one usage line naming the option, exit 2
        cli([*args[:4], "--noise-px", "-1", "--out", str(tmp_path / "o2")])
    assert exc.value.code == 2 and "--noise-px" in capsys.readouterr().err
