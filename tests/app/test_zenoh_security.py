"""Zenoh TLS listener and access control, each in its own network namespace; certificates made here."""

from __future__ import annotations

import json
import shutil
import subprocess
import time
from pathlib import Path

import pytest
import zenoh

from app.sinks.base import RunContext
from app.sinks.zenoh_config import ZenohConfig, session_config
from app.sinks.zenoh_sink import ZenohSink
from mavlink_bridge.testing import free_udp_port, make_result, make_track, wait_for
from perception.types import CameraIntrinsics
from sim_fixtures.netns import in_own_netns, netns_available

needs_openssl = pytest.mark.skipif(
    shutil.which("openssl") is None, reason="openssl CLI makes the test certificates"
)


def make_certs(d: Path) -> dict[str, Path]:
    """A throw-away CA and a server certificate for localhost / 127.0.0.1 (EC P-256, valid 2 days)."""

    def ossl(*args: str) -> None:
        subprocess.run(["openssl", *args], check=True, capture_output=True, cwd=d)

    ossl("req", "-x509", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
         "-keyout", "ca.key", "-out", "ca.pem", "-days", "2", "-subj", "/CN=eyeinsky-test-ca")  # fmt: skip
    ossl("req", "-newkey", "ec", "-pkeyopt", "ec_paramgen_curve:prime256v1", "-nodes",
         "-keyout", "srv.key", "-out", "srv.csr", "-subj", "/CN=localhost")  # fmt: skip
    (d / "ext.cnf").write_text(
        "subjectAltName=DNS:localhost,IP:127.0.0.1\nbasicConstraints=CA:FALSE\n"
        "keyUsage=digitalSignature\nextendedKeyUsage=serverAuth,clientAuth\n"
    )
    ossl("x509", "-req", "-in", "srv.csr", "-CA", "ca.pem", "-CAkey", "ca.key", "-CAcreateserial",
         "-out", "srv.pem", "-days", "2", "-extfile", "ext.cnf")  # fmt: skip
    (d / "srv.key").chmod(0o600)
    return {"ca": d / "ca.pem", "cert": d / "srv.pem", "key": d / "srv.key"}


def _ctx() -> RunContext:
    return RunContext(
        out_dir=None, modality="rgb", intrinsics=CameraIntrinsics.from_hfov(640, 480, 0.6), fps=30.0,
        config={"mavlink": {"signing_key": "never-served"}},
    )  # fmt: skip


def _ground(connect: str, root_ca: Path | None = None):
    conf = session_config("peer", [connect], [], False)
    if root_ca is not None:
        conf.insert_json5("transport/link/tls/root_ca_certificate", json.dumps(str(root_ca)))
    return zenoh.open(conf)


def _feed(sink: ZenohSink, n: int = 40) -> None:
    for i in range(n):
        sink.write(make_result([make_track(1, [10, 10, 40, 30])], seq=i))
        time.sleep(0.03)


@needs_openssl
@in_own_netns
def test_tls_listener_serves_tls_peers_and_refuses_plain_tcp(tmp_path):
    certs = make_certs(tmp_path)
    port = free_udp_port()
    cfg = ZenohConfig(
        enabled=True, required=True, listen=[f"tls/127.0.0.1:{port}"],
        tls_certificate_file=str(certs["cert"]), tls_private_key_file=str(certs["key"]),
    )  # fmt: skip
    sink = ZenohSink(cfg)
    sink.open(_ctx())
    tls_got, plain_got = [], []
    g_tls = _ground(f"tls/localhost:{port}", certs["ca"])
    g_plain = _ground(f"tcp/127.0.0.1:{port}")
    try:
        g_tls.declare_subscriber("eyeinsky/uav1/tracks", lambda s: tls_got.append(s))
        g_plain.declare_subscriber("eyeinsky/uav1/tracks", lambda s: plain_got.append(s))
        time.sleep(1.0)
        _feed(sink)
        assert wait_for(lambda: len(tls_got) >= 20, 5.0), len(tls_got)
        assert plain_got == []  # a TLS listener does not speak to a plain TCP peer
    finally:
        sink.close()
        g_tls.close()
        g_plain.close()


@pytest.mark.skipif(not netns_available(), reason="needs its own network namespace for a second interface")
@in_own_netns
def test_access_control_denies_non_loopback_peers_and_keys_outside_the_allow_list():
    # a second interface inside this namespace stands for the radio link
    for cmd in ("ip link add v0 type veth peer name v1", "ip addr add 10.9.0.1/24 dev v0",
                "ip link set v0 up", "ip link set v1 up"):  # fmt: skip
        subprocess.run(cmd.split(), check=True)
    p_lo, p_radio = free_udp_port(), free_udp_port()
    cfg = ZenohConfig(
        enabled=True, required=True, listen=[f"tcp/127.0.0.1:{p_lo}", f"tcp/10.9.0.1:{p_radio}"],
        access_control=True, acl_key_exprs=["{prefix}/tracks", "{prefix}/status"], acl_interfaces=["lo"],
    )  # fmt: skip
    sink = ZenohSink(cfg)
    sink.open(_ctx())
    local_got, radio_got = [], []
    local = _ground(f"tcp/127.0.0.1:{p_lo}")
    radio = _ground(f"tcp/10.9.0.1:{p_radio}")
    try:
        local.declare_subscriber("eyeinsky/uav1/tracks", lambda s: local_got.append(s))
        radio.declare_subscriber("eyeinsky/uav1/tracks", lambda s: radio_got.append(s))
        # the radio peer is connected (so the silence below is the ACL, not a dead link)
        assert wait_for(lambda: len(list(radio.info.peers_zid())) > 0, 5.0)
        time.sleep(1.0)
        _feed(sink)
        assert wait_for(lambda: len(local_got) >= 20, 5.0), len(local_got)
        assert radio_got == []  # default deny: the non-loopback peer gets nothing
        # config is not in the allow-list: even the loopback peer gets no reply
        replies = list(local.get("eyeinsky/uav1/config", timeout=1.5))
        assert [r for r in replies if r.ok is not None] == []
    finally:
        sink.close()
        local.close()
        radio.close()


def test_tls_endpoint_without_its_key_fails_at_start_up_naming_the_key(tmp_path, capsys):
    from app.cli import main

    conf = tmp_path / "tls.yaml"
    conf.write_text('zenoh:\n  enabled: true\n  listen: ["tls/127.0.0.1:7447"]\n')
    assert main(["run", "--config", str(conf), "--no-progress", "--out", str(tmp_path / "o")]) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "zenoh.tls_private_key_file" in err[0], err
    assert not (tmp_path / "o").exists()  # stopped before anything was written
