"""Telemetry CSV rows with NaN/inf are skipped and counted; out-of-order rows are counted and sorted."""

from __future__ import annotations

import math

from app.sources.telemetry import read_telemetry_csv


def test_nan_and_out_of_order_rows_are_counted(tmp_path):
    p = tmp_path / "telemetry.csv"
    p.write_text(
        "t,roll,pitch,yaw\n"
        "0.00,0.1,0.0,0.0\n"
        "0.02,nan,0.0,0.0\n"  # line 3: NaN
        "0.04,0.1,inf,0.0\n"  # line 4: inf
        "0.10,0.1,0.0,0.0\n"
        "0.06,0.1,0.0,0.0\n"  # line 6: back in time
        "0.06,0.1,0.0,0.0\n"  # line 7: repeated
        "nan,0.1,0.0,0.0\n"  # line 8: no time
    )
    atts, _, warns = read_telemetry_csv(p)
    assert [a.timestamp for a in atts] == [0.0, 0.06, 0.06, 0.1]
    assert all(math.isfinite(a.roll) and math.isfinite(a.pitch) for a in atts)
    assert any("skipped 3 telemetry row(s) with NaN/inf values, first at line 3" in w for w in warns), warns
    assert any("2 telemetry row(s) out of time order or repeated (first at line 6)" in w for w in warns), (
        warns
    )
