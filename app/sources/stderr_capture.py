"""What native libraries (FFmpeg inside OpenCV) print on file descriptor 2 while a call runs.

FFmpeg reports why it cannot open a file (``moov atom not found``) on the process's stderr, past
Python, and OpenCV only returns False. Capturing the descriptor for the duration of the open lets the
one-line error say why, instead of a raw FFmpeg line printed above it.
"""

from __future__ import annotations

import os
import re
import sys
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager

# FFmpeg's log prefix: "[mov,mp4,m4a,3gp,3g2,mj2 @ 0x5581...] "
_AV_PREFIX = re.compile(r"^\[[^\]]* @ 0x[0-9a-fA-F]+\]\s*")


@contextmanager
def captured_stderr() -> Iterator[list[str]]:
    """Redirect descriptor 2 to a temporary file inside the block; the list gets its lines after it.

    Anything another thread writes to stderr meanwhile is captured too, so keep the block short (an
    open, a first read). Where descriptor 2 cannot be redirected, nothing is captured.
    """
    lines: list[str] = []
    try:
        sys.stderr.flush()
        saved = os.dup(2)
    except (OSError, ValueError):
        yield lines
        return
    with tempfile.TemporaryFile() as tmp:
        os.dup2(tmp.fileno(), 2)
        try:
            yield lines
        finally:
            os.dup2(saved, 2)
            os.close(saved)
            tmp.seek(0)
            text = tmp.read().decode("utf-8", "replace")
            lines.extend(ln.strip() for ln in text.splitlines() if ln.strip())


def native_reason(lines: list[str]) -> str:
    """FFmpeg's lines without their ``[demuxer @ address]`` prefixes, joined with '; ' ('' if none)."""
    seen: list[str] = []
    for ln in lines:
        msg = _AV_PREFIX.sub("", ln)
        if msg and msg not in seen:
            seen.append(msg)
    return "; ".join(seen)
