"""The MAVLink signing key never leaves the process: not in the run directory, Zenoh, logs or stdout."""

from __future__ import annotations

import hashlib
import json
import stat
from pathlib import Path

import pytest

from app.config import load_app_config
from app.errors import ConfigError
from common.redaction import MASK, redact
from mavlink_bridge.secrets import ENV_SIGNING_KEY
from sim_fixtures.netns import run_python_isolated

SCRIPTS = Path(__file__).parent / "netns_scripts"
KEY = "hunter2-correct-horse-battery-staple-7f3a"


def _forms(key: str) -> list[str]:
    """The key and what is derived from it (the 32-byte secret in hex): none may appear anywhere."""
    return [key, hashlib.sha256(key.encode()).hexdigest()]


def test_signing_key_appears_nowhere_in_run_dir_zenoh_or_logs(tmp_path):
    r = run_python_isolated(SCRIPTS / "secret_run.py", str(tmp_path), KEY, timeout=90)
    assert r.returncode == 0, r.stderr[-3000:]
    zen = json.loads((tmp_path / "zenoh.json").read_text())
    replies = [m for m in zen if '"mavlink"' in m and '"signing_link_id"' in m]
    assert replies, "the ground station got no config reply"
    conf = json.loads(replies[0])
    assert conf["mavlink"]["signing_key"] == MASK  # says signing is on, not with which key
    # the status topic carries the bridge's counters
    status = [json.loads(m) for m in zen if '"state"' in m and '"uptime_s"' in m]
    assert any(st.get("mavlink", {}).get("rx", {}).get("ok", 0) > 0 for st in status)
    run = tmp_path / "run"
    assert json.loads((run / "config.json").read_text())["mavlink"]["signing_key"] == MASK
    assert stat.S_IMODE((run / "config.json").stat().st_mode) == 0o640
    assert json.loads((run / "summary.json").read_text())["frames"] == 60
    log = (tmp_path / "log.txt").read_text()
    assert "MAVLink autopilot link up" in log  # the signed link worked: the key was used, only never shown
    texts = {p.name: p.read_bytes().decode(errors="replace") for p in run.rglob("*") if p.is_file()}
    texts |= {"log": log, "stdout": r.stdout, "stderr": r.stderr, "zenoh": "\n".join(zen)}
    for form in _forms(KEY):
        leaks = [name for name, text in texts.items() if form in text]
        assert not leaks, f"key form {form[:6]}... found in {leaks}"


def _cli(capsys, *args: str) -> tuple[int, str, str]:
    """``eyeinsky run ARGS`` in this process (a subprocess per call costs seconds of imports)."""
    from app.cli import main

    capsys.readouterr()
    rc = main(["run", *args])
    out = capsys.readouterr()
    return rc, out.out, out.err


def test_print_config_masks_inline_file_and_env_keys(tmp_path, capsys, monkeypatch):
    key_file = tmp_path / "mav.key"
    key_file.write_text(KEY + "\n")
    key_file.chmod(0o600)
    inline = tmp_path / "inline.yaml"
    inline.write_text(f"mavlink:\n  signing_key: {KEY}\n")
    by_file = tmp_path / "file.yaml"
    by_file.write_text(f"mavlink:\n  signing_key_file: {key_file}\n")
    outs = [
        _cli(capsys, "--config", str(inline), "--print-config"),
        _cli(capsys, "--config", str(by_file), "--print-config"),
    ]
    monkeypatch.setenv(ENV_SIGNING_KEY, KEY)
    outs.append(_cli(capsys, "--print-config"))
    monkeypatch.delenv(ENV_SIGNING_KEY)
    for rc, out, err in outs:
        assert rc == 0, err
        assert "signing_key: '***'" in out
        assert KEY not in out + err
    # a key given both ways is refused, naming both keys and not the value
    both = tmp_path / "both.yaml"
    both.write_text(f"mavlink:\n  signing_key: {KEY}\n  signing_key_file: {key_file}\n")
    rc, out, err = _cli(capsys, "--config", str(both), "--print-config")
    assert rc != 0 and "signing_key_file" in err and KEY not in out + err


def test_key_from_file_and_env_reaches_the_config_unmasked_in_memory(tmp_path, monkeypatch):
    key_file = tmp_path / "k"
    key_file.write_text(KEY)
    cfg = load_app_config(overrides={"mavlink": {"signing_key_file": str(key_file)}})
    assert cfg.mavlink.signing_key.get_secret_value() == KEY
    assert KEY not in repr(cfg) and KEY not in str(cfg.model_dump(mode="json"))
    monkeypatch.setenv(ENV_SIGNING_KEY, KEY)
    assert load_app_config().mavlink.signing_key.get_secret_value() == KEY
    with pytest.raises(ConfigError, match="cannot read"):
        load_app_config(overrides={"mavlink": {"signing_key_file": str(tmp_path / "missing")}})


def test_a_rejected_secret_is_not_echoed_in_the_error():
    with pytest.raises(ConfigError) as e:
        load_app_config(overrides={"mavlink": {"signing_key": [KEY]}})
    assert "signing_key" in str(e.value) and KEY not in str(e.value)


def test_redact_masks_secret_keys_and_url_passwords_only():
    data = {
        "source": {"spec": "rtsp://admin:s3cret@10.0.0.5/stream"},
        "zenoh": {"key_prefix": "eyeinsky/{vehicle}", "password": "pw"},
        "mavlink": {"signing_key": None, "signing_key_file": "/etc/k"},
    }
    out = redact(data)
    assert out["source"]["spec"] == "rtsp://admin:***@10.0.0.5/stream"
    assert out["zenoh"] == {"key_prefix": "eyeinsky/{vehicle}", "password": MASK}
    assert out["mavlink"] == {"signing_key": None, "signing_key_file": "/etc/k"}


def test_camera_url_password_is_masked_in_the_error_and_the_log(tmp_path, capsys, caplog):
    quick = tmp_path / "quick.yaml"  # give up on the (unreachable) camera at once
    quick.write_text("source:\n  live_read_timeout_s: 0.5\n  live_reconnect_s: 0\n")
    url = "rtsp://admin:pa55word-x@127.0.0.1:1/stream"
    rc, out, err = _cli(
        capsys, "--source", url, "--config", str(quick), "--out", str(tmp_path / "o"), "--no-progress"
    )
    assert rc != 0
    assert "pa55word-x" not in out + err + caplog.text
    assert "admin:***@" in out + err
