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


SUMMARY_RESERVE = ".summary.reserve"
RESERVE_BYTES = 256 << 10


def reserve_space(path: str | Path, size: int = RESERVE_BYTES) -> bool:
    """Allocate ``size`` bytes in ``path`` now, so that deleting it later frees room on a full disk.

    The run's summary is written last, when the video may have filled the disk; it is what says
    which output failed, so its room is set aside at start. False when even that failed.
    """
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o600)
    except OSError:
        return False
    try:
        try:
            os.posix_fallocate(fd, 0, size)
        except (AttributeError, OSError):  # no fallocate here (tmpfs has it): write zeros instead
            os.write(fd, b"\0" * size)
        return True
    except OSError:
        return False
    finally:
        os.close(fd)


def release_space(path: str | Path) -> None:
    """Delete a reservation made by :func:`reserve_space` (nothing if there is none)."""
    with contextlib.suppress(OSError):
        os.unlink(path)
