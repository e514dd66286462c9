"""telemetry.csv replay into the AttitudeBuffer, and the file/video source edge cases."""

from __future__ import annotations

import math

import pytest

from app.errors import InputError
from app.sources.factory import source_kind
from app.sources.telemetry import TelemetryReplay, read_telemetry_csv
from perception.egomotion.attitude_buffer import AttitudeBuffer

HEADER = "t,roll,pitch,yaw,rollspeed,pitchspeed,yawspeed,gq_w,gq_x,gq_y,gq_z,lat,lon,alt,vn,ve,vd\n"


def write_csv(path, rows):
    path.write_text(HEADER + "".join(",".join(str(v) for v in r) + "\n" for r in rows))
    return path


def test_replay_interpolates_at_frame_times(tmp_path):
    rows = [
        (k / 50, 0.0, 0.0, 0.01 * k, 0, 0, 0.5, 1, 0, 0, 0, 57.7, 11.9, 100 + k, 1, 0, 0) for k in range(200)
    ]
    atts, poss, warns = read_telemetry_csv(write_csv(tmp_path / "t.csv", rows))
    assert len(atts) == 200 and len(poss) == 200 and warns == []
    assert atts[0].gimbal_q == (1.0, 0.0, 0.0, 0.0)
    # a small ring buffer works because samples are pushed lazily as the clock advances
    rep = TelemetryReplay(atts, poss, AttitudeBuffer(max_samples=64))
    for t in (0.0, 0.51, 1.0 / 3.0, 2.5, 3.9):
        att, pos = rep.at(t)
        assert att is not None and att.yaw == pytest.approx(0.5 * t, abs=1e-6)
        assert pos is not None and pos.timestamp <= t and t - pos.timestamp < 0.02 + 1e-9
    att, pos = rep.at(10.0)  # long after the last sample: stale, not made up
    assert att is None


def test_bad_rows_are_skipped_and_reported(tmp_path):
    p = tmp_path / "t.csv"
    p.write_text(
        HEADER + "0,0,0,0,0,0,0,,,,,,,,,,\n0.02,abc,0,0,0,0,0,,,,,,,,,,\n0.04,0,0,0,0,0,0,,,,,,,,,,\n"
    )
    atts, poss, warns = read_telemetry_csv(p)
    assert len(atts) == 2 and poss == [] and atts[0].gimbal_q is None
    assert len(warns) == 1 and "line 3" in warns[0] and str(p) in warns[0]


def test_nan_rows_never_come_out_of_the_buffer(tmp_path):
    rows = [
        (k / 50, "nan" if k == 5 else 0.1, 0, 0, 0, 0, 0, "", "", "", "", "", "", "", "", "", "")
        for k in range(10)
    ]
    atts, _, _ = read_telemetry_csv(write_csv(tmp_path / "t.csv", rows))
    rep = TelemetryReplay(atts, [], AttitudeBuffer())
    for k in range(10):
        att, _ = rep.at(k / 50)
        assert att is not None and math.isfinite(att.roll)


def test_missing_file_and_columns_name_the_file(tmp_path):
    with pytest.raises(InputError, match="nope.csv: telemetry file not found"):
        read_telemetry_csv(tmp_path / "nope.csv")
    p = tmp_path / "x.csv"
    p.write_text("time,roll\n0,0\n")
    with pytest.raises(InputError, match="lacks column"):
        read_telemetry_csv(p)


@pytest.mark.parametrize(
    ("spec", "kind"),
    [
        ("sim:M2", "sim"),
        ("0", "live"),
        ("rtsp://10.0.0.2/live", "live"),
        ("v4l2src ! videoconvert ! appsink", "live"),
        ("clip.mp4", "file"),
        ("/data/a b.avi", "file"),
        ("/data/missing!.mp4", "live"),
    ],
)
def test_source_kind(spec, kind):
    assert source_kind(spec) == kind


def test_an_existing_file_whose_name_has_a_bang_is_a_file_not_a_pipeline(tmp_path):
    p = tmp_path / "wow!.mp4"
    p.write_bytes(b"")
    assert source_kind(str(p)) == "file"


def test_a_binary_file_given_as_csv_is_one_clear_error(tmp_path):
    p = tmp_path / "garbage.csv"
    p.write_bytes(bytes(range(128, 256)) * 8)
    with pytest.raises(InputError, match="garbage.csv: not a telemetry CSV .*tlog"):
        read_telemetry_csv(p)
    big = tmp_path / "bigfield.csv"
    big.write_text(HEADER + "0," + "9" * 200_000 + "\n")
    with pytest.raises(InputError, match="bigfield.csv: not a telemetry CSV"):
        read_telemetry_csv(big)


def test_the_flights_tlog_is_read_with_its_gimbal_and_position_and_an_offset_applies():
    from app.sources.telemetry import read_telemetry
    from sim_fixtures.replay import SITL_LOG_DIR

    tlog = SITL_LOG_DIR / "b_yaw_sweep.tlog"
    atts, poss, warns = read_telemetry(tlog)
    assert warns == [] and atts[0].timestamp == 0.0 and len(atts) > 100 and len(poss) > 10
    ts = [a.timestamp for a in atts]
    assert all(b >= a for a, b in zip(ts, ts[1:], strict=False))
    assert any(a.gimbal_q is not None for a in atts)
    # the sweep: yaw moves by tens of degrees over the log
    yaw = [a.yaw for a in atts]
    assert max(yaw) - min(yaw) > math.radians(30)
    shifted, shifted_pos, _ = read_telemetry(tlog, offset_s=2.5)
    assert shifted[0].timestamp == -2.5 and shifted[10].yaw == atts[10].yaw
    assert shifted_pos[0].timestamp == pytest.approx(poss[0].timestamp - 2.5)


def test_a_tlog_that_is_not_a_mavlink_log_is_one_clear_error(tmp_path):
    from app.sources.telemetry import read_telemetry

    p = tmp_path / "x.tlog"
    p.write_bytes(bytes(range(256)) * 4)
    with pytest.raises(InputError, match="x.tlog"):
        read_telemetry(p)
    with pytest.raises(InputError, match="nope.tlog"):
        read_telemetry(tmp_path / "nope.tlog")
