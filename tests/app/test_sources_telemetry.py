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
    ],
)
def test_source_kind(spec, kind):
    assert source_kind(spec) == kind
