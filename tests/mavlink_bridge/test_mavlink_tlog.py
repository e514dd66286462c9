"""mavlink_bridge.tlog: the real SITL logs read into pipeline types."""

from __future__ import annotations

import math

import pytest

from mavlink_bridge.tlog import TlogError, read_tlog
from perception.geometry.rotations import matrix_to_euler, quat_to_matrix


def test_a_sitl_log_gives_every_attitude_with_the_gimbal_the_mount_reported(sitl_dir):
    samples = read_tlog(sitl_dir / "b_yaw_sweep.tlog")
    assert len(samples) == 2059  # the log's ATTITUDE count (fixtures README); the companion's own are skipped
    t = [a.timestamp for a, _ in samples]
    assert t[0] == 0.0 and all(b > a for a, b in zip(t, t[1:], strict=False))
    assert t[-1] == pytest.approx(41.2, abs=0.3)
    # The (-60 deg pitch, 45 deg yaw) gimbal command of t_seg 9.31 s, as the servo mount reports it.
    att = min(samples, key=lambda s: abs(s[0].timestamp - 11.0))[0]
    _, pitch, yaw = matrix_to_euler(quat_to_matrix(att.gimbal_q))
    assert (math.degrees(pitch), math.degrees(yaw)) == pytest.approx((-60.0, 45.0), abs=0.5)
    assert att.gimbal_frame == "body"
    assert any(p is not None for _, p in samples)


def test_a_log_without_that_vehicle_or_no_log_is_a_clear_error(sitl_dir, tmp_path):
    with pytest.raises(TlogError, match="no ATTITUDE from system 7 component 1"):
        read_tlog(sitl_dir / "a_hover.tlog", system_id=7)
    with pytest.raises(TlogError, match="tlog not found"):
        read_tlog(tmp_path / "missing.tlog")
