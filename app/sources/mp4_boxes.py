"""Why an MP4/MOV cannot be decoded at all: its index (``moov``) is missing.

A regular MP4 writes its index last. A recording cut off before it was finalised (a crash, a
power loss, ``head -c``) holds the frames in ``mdat`` but no ``moov``: FFmpeg cannot find where a
frame starts or which codec settings to use, so not one frame decodes. Files with the index first
(``faststart``) or fragmented ones (``moof`` per fragment, as ``eyeinsky run`` writes) read up to
where they were cut.
"""

from __future__ import annotations

import struct
from pathlib import Path

MP4_SUFFIXES = (".mp4", ".m4v", ".mov", ".3gp")


def top_level_boxes(path: Path, limit: int = 10_000) -> list[str]:
    """The types of the top-level boxes of an ISO-BMFF file, in order (stops at a cut or bad box)."""
    out: list[str] = []
    size_total = path.stat().st_size
    with open(path, "rb") as fh:
        pos = 0
        while pos + 8 <= size_total and len(out) < limit:
            fh.seek(pos)
            head = fh.read(16)
            size, kind = struct.unpack(">I4s", head[:8])
            if size == 1 and len(head) >= 16:
                size = struct.unpack(">Q", head[8:16])[0]
            elif size == 0:
                size = size_total - pos
            if size < 8 or not kind.isascii():
                break
            out.append(kind.decode("ascii", "replace"))
            pos += size
    return out


def missing_index_reason(path: Path) -> str | None:
    """A one-line explanation when ``path`` is an MP4 whose ``moov`` index is missing, else None."""
    if path.suffix.lower() not in MP4_SUFFIXES:
        return None
    try:
        boxes = top_level_boxes(path)
    except (OSError, struct.error):
        return None
    if "ftyp" not in boxes[:2] or "moov" in boxes or "moof" in boxes:
        return None
    return (
        "an MP4 without its index ('moov' box): the recording was cut off before it was finalised "
        "(a crash, a power loss, a copy cut short), and no frame of such a file can be decoded. "
        "Rebuild the index with a repair tool that uses a good file from the same camera (e.g. untrunc), "
        "and record fragmented MP4 or MKV, which survive being cut"
    )
