"""``eyeinsky sim autopilot --serial URL --param NAME=VALUE``: the links and parameters of the fake."""

from __future__ import annotations

import threading
import time

import pytest

from app.cli import main
from mavlink_bridge.mav import mavlink2 as M
from mavlink_bridge.testing import free_tcp_port, free_udp_port
from sim_fixtures.autopilot.peer import Peer


def test_serial_link_and_param_from_the_command_line(capsys):
    p0, p1 = free_udp_port(), free_tcp_port()
    argv = ["sim", "autopilot", "--url", f"udpin:127.0.0.1:{p0}", "--serial", f"tcpin:127.0.0.1:{p1}"]
    argv += ["--param", "PRX1_TYPE=2", "--duration", "8"]
    rc: list[int] = []
    t = threading.Thread(target=lambda: rc.append(main(argv)))
    t.start()
    comp = None
    for _ in range(100):  # until the command has opened its links
        try:
            comp = Peer(f"tcp:127.0.0.1:{p1}", 1, 191, M.MAV_TYPE_ONBOARD_CONTROLLER)  # the companion's port
            break
        except OSError:
            time.sleep(0.05)
    assert comp is not None
    gcs = Peer(f"udpout:127.0.0.1:{p0}")
    try:
        ack = gcs.command((1, 1), M.MAV_CMD_COMPONENT_ARM_DISARM, 1)
        assert ack is not None and ack.result == M.MAV_RESULT_FAILED  # PRX1_TYPE=2 came from --param
        assert comp.wait("HEARTBEAT", 4.0, lambda m: m.get_srcComponent() == 1) is not None
        comp.heartbeat()  # now that the GCS link has been heard, the fake routes it there
        assert gcs.wait("HEARTBEAT", 4.0, lambda m: m.get_srcComponent() == 191) is not None  # routed
    finally:
        t.join(20)
        comp.close()
        gcs.close()
    assert rc == [0]
    assert f"tcpin:127.0.0.1:{p1}" in capsys.readouterr().out


@pytest.mark.parametrize("value", ["PRX1_TYPE", "NOPE=1", "PRX1_TYPE=x", "ADSB_TYPE=nan"])
def test_bad_param_is_one_clear_error(capsys, value):
    argv = ["sim", "autopilot", "--url", "udpout:127.0.0.1:14599", "--duration", "0.2", "--param", value]
    assert main(argv) == 1
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "--param" in err[0]
