"""Bad arguments to ``eyeinsky sim render|autopilot`` fail up front with one clear line and exit 1."""

from __future__ import annotations

import pytest

from app.cli import main


def _one_line_error(capsys) -> str:
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1, err
    return err


@pytest.mark.parametrize(
    ("flag", "value"),
    [
        ("--telemetry-hz", "0"),
        ("--telemetry-hz", "-5"),
        ("--telemetry-hz", "nan"),
        ("--telemetry-hz", "inf"),
        ("--telemetry-hz", "1e7"),
        ("--seed", "-1"),
    ],
)
def test_render_rejects_bad_value_before_rendering(tmp_path, capsys, flag, value):
    out = tmp_path / "out"
    rc = main(["sim", "render", "--out", str(out), "--scenario", "M2", "--size", "64x64", flag, value])
    assert rc == 1
    assert flag in _one_line_error(capsys)
    assert not out.exists()  # nothing rendered, so no half-written scenario folder


@pytest.mark.parametrize(
    ("flag", "value"),
    [
        ("--url", "udpout:127.0.0.1:99999"),
        ("--url", "udpout:127.0.0.1:0"),
        ("--url", "/tmp/somefile"),
        ("--sysid", "300"),
        ("--sysid", "-1"),
        ("--sysid", "0"),
        ("--gimbal-flags", "-1"),
        ("--gimbal-flags", "65536"),
        ("--gimbal-flags", "99999999999"),
        ("--rate-hz", "inf"),
        ("--rate-hz", "1e9"),
        ("--rate-hz", "0"),
        ("--rate-hz", "-5"),
        ("--rate-hz", "nan"),
        ("--duration", "0"),
        ("--duration", "-1"),
        ("--duration", "nan"),
        ("--seed", "-1"),
    ],
)
def test_autopilot_rejects_bad_value(capsys, flag, value):
    argv = ["sim", "autopilot", "--url", "udpout:127.0.0.1:14599", "--duration", "0.2", flag, value]
    assert main(argv) == 1
    assert flag in _one_line_error(capsys)


def test_autopilot_accepts_widest_valid_values(capsys):
    argv = ["sim", "autopilot", "--url", "udpout:127.0.0.1:65535", "--duration", "0.1"]
    argv += ["--sysid", "255", "--gimbal-flags", "65535", "--rate-hz", "1000"]
    assert main(argv) == 0
    assert "error" not in capsys.readouterr().err


def test_autopilot_streaming_failure_exits_1(monkeypatch, capsys):
    from sim_fixtures import fake_autopilot

    def refuse(self, *a, **k):  # what a link that starts failing its sends raises
        raise OSError("sendto failed")

    monkeypatch.setattr(fake_autopilot.FakeAutopilot, "_send_stream", refuse)
    argv = ["sim", "autopilot", "--url", "udpout:127.0.0.1:14599", "--duration", "5"]
    assert main(argv) == 1  # and promptly: the command stops when the thread dies, not after 5 s
    err = _one_line_error(capsys)
    assert "--url" in err and "sendto failed" in err


def test_interrupted_render_leaves_no_partial_files(tmp_path):
    from sim_fixtures.export import render_to_dir
    from sim_fixtures.scenario import get_scenario

    sc = get_scenario("M2", seed=0, width=64, height=64, hfov=0.6, duration_s=0.5)

    def interrupt(done, total):
        if done == 3:
            raise KeyboardInterrupt

    with pytest.raises(KeyboardInterrupt):
        render_to_dir(sc, tmp_path, ("rgb",), progress=interrupt)
    assert sorted(p.name for p in tmp_path.rglob("*") if p.is_file()) == []

    summary = render_to_dir(sc, tmp_path, ("rgb",))
    names = sorted(p.relative_to(tmp_path).as_posix() for p in tmp_path.rglob("*") if p.is_file())
    assert names == ["camera.json", "gt.json", "gt/gt.txt", "rgb.mp4", "seqinfo.ini", "telemetry.csv"]
    assert summary["frames"] == sc.num_frames
