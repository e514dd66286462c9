"""`eyeinsky bench models`' int8-vs-fp32 table: every row has as many cells as the header names."""

from bench.models import _precision_md


def test_precision_table_rows_match_the_header():
    row = {
        "model": "eyeinsky_det",
        "camera": "rgb",
        "frame": "640x512",
        "fp32_ms": 65.0,
        "int8_ms": 56.9,
        "fp32_min_ms": 47.9,
        "int8_min_ms": 42.2,
        "picked": "fp32",
        "default": True,
    }
    missing = dict(row, int8_ms=None, int8_min_ms=None)
    md = _precision_md([row, missing], dot=False)
    lines = [ln for ln in md.splitlines() if ln.startswith("|")]
    header = [c.strip() for c in lines[0].strip("|").split("|")]
    assert "fp32 min ms" in header and "int8 min ms" in header
    for ln in lines[1:]:
        assert ln.count("|") == lines[0].count("|"), ln
    cells = [c.strip() for c in lines[2].strip("|").split("|")]
    assert dict(zip(header, cells, strict=True))["int8 min ms"] == "42.20"
    assert dict(zip(header, cells, strict=True))["picked here"] == "fp32"
