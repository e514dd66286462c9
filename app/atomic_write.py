"""Write a whole file or nothing: temp file in the same directory, fsync, rename, fsync the directory.

A reader (or the next run after a crash, a kill or a full disk) sees either the previous content or
the complete new one, never a 0-byte or half-written ``summary.json``.
"""

from __future__ import annotations

import contextlib
import json
import os
import tempfile
from pathlib import Path
from typing import Any


def write_bytes_atomic(path: str | Path, data: bytes, mode: int = 0o640) -> None:
    """Replace ``path`` by ``data`` atomically, with permissions ``mode``.

    Raises:
        OSError: the write failed (ENOSPC included); ``path`` is then untouched and no temp file is left.
    """
    p = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent)
    try:
        with os.fdopen(fd, "wb") as fh:
            fh.write(data)
            fh.flush()
            os.fsync(fh.fileno())
        os.chmod(tmp, mode)
        os.replace(tmp, p)
    except BaseException:
        with contextlib.suppress(OSError):
            os.unlink(tmp)
        raise
    with contextlib.suppress(OSError):  # the rename itself durable; not every filesystem allows it
        dfd = os.open(p.parent, os.O_RDONLY)
        try:
            os.fsync(dfd)
        finally:
            os.close(dfd)


def write_json_atomic(path: str | Path, obj: Any, mode: int = 0o640) -> None:
    """``json.dumps(obj, indent=2)`` written with :func:`write_bytes_atomic`."""
    write_bytes_atomic(path, (json.dumps(obj, indent=2) + "\n").encode(), mode)
