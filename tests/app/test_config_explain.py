"""``eyeinsky run --print-config --explain``: the resolved config with each key's description."""

from __future__ import annotations

import yaml

from app.cli import main


def _printed(capsys, *args: str) -> str:
    assert main(["run", *args]) == 0
    return capsys.readouterr().out


def test_explained_config_is_the_same_yaml_with_descriptions(tmp_path, capsys):
    cfg = tmp_path / "c.yaml"
    cfg.write_text(
        "source:\n  spec: rtsp://pilot:hunter2@10.0.0.5/live\n"
        f"mavlink:\n  url: udpin:127.0.0.1:14551\n  signing_key: '{'ab' * 32}'\n"
    )
    plain = _printed(capsys, "--print-config", "--config", str(cfg))
    explained = _printed(capsys, "--print-config", "--config", str(cfg), "--explain")
    assert yaml.safe_load(explained) == yaml.safe_load(plain)  # loads back to the very same values
    lines = explained.splitlines()
    assert lines[0] == plain.splitlines()[0]  # the "# profile: ..." header
    assert "  heartbeat_interval_s: 1.0  # seconds between our HEARTBEATs" in lines
    assert "tracker:  # the multi-object tracker (BYTE) and its policies" in lines
    assert any(line.startswith("  reentry:  # ") for line in lines)  # a nested section, described
    drone = lines.index("    drone:")  # geometry.size_priors, a dict of models, stays a nested mapping
    assert lines[drone + 1].startswith("      size_m: 0.6")
    # secrets stay masked as in the plain dump
    assert "hunter2" not in explained and ("ab" * 32) not in explained
    assert "  signing_key: '***'  # MAVLink 2 signing" in explained


def test_explain_alone_prints_the_explained_config(capsys):
    assert _printed(capsys, "--explain") == _printed(capsys, "--print-config", "--explain")
