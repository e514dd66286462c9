"""``tracks.jsonl`` (one line per frame) and MOTChallenge predictions, flushed every frame."""

from __future__ import annotations

import contextlib
import json
import os
from pathlib import Path
from typing import IO

from app.sinks.base import RunContext
from perception.serialize import frame_result_to_dict
from perception.types import FrameResult, Track, TrackState


def reportable(track: Track) -> bool:
    """Tracks that count as output for a frame: confirmed and matched to a detection in it."""
    return track.state == TrackState.CONFIRMED and track.time_since_update == 0


def mot_lines(result: FrameResult) -> list[str]:
    """``frame(1-based),id,x,y,w,h,score,-1,-1,-1,class_name`` for each reportable track."""
    out = []
    n = result.frame.seq + 1
    for t in result.tracks:
        if not reportable(t):
            continue
        x1, y1, x2, y2 = (float(v) for v in t.box)
        out.append(
            f"{n},{t.track_id},{x1:.2f},{y1:.2f},{x2 - x1:.2f},{y2 - y1:.2f},{t.score:.4f},-1,-1,-1,{t.label}"
        )
    return out


class FilesSink:
    """Writes ``tracks.jsonl`` and ``mot.txt`` in the run directory; every frame is flushed.

    Both files are valid after any interruption: each line is written whole and flushed before
    the next frame, and a line torn by a failed write (ENOSPC) is cut off at close, so the worst
    case is missing final frames, never a torn line.
    """

    name = "files"

    def __init__(
        self,
        jsonl: bool = True,
        mot: bool = True,
        jsonl_name: str = "tracks.jsonl",
        mot_name: str = "mot.txt",
    ) -> None:
        self._want = (jsonl, mot)
        self._names = (jsonl_name, mot_name)
        self._jsonl: IO[str] | None = None
        self._mot: IO[str] | None = None
        self.paths: list[Path] = []

    def open(self, ctx: RunContext) -> None:
        if ctx.out_dir is None:
            raise ValueError("FilesSink needs an output directory")
        ctx.out_dir.mkdir(parents=True, exist_ok=True)
        if self._want[0]:
            p = ctx.out_dir / self._names[0]
            self._jsonl = p.open("w")
            self.paths.append(p)
        if self._want[1]:
            p = ctx.out_dir / self._names[1]
            self._mot = p.open("w")
            self.paths.append(p)

    def write(self, result: FrameResult) -> None:
        if self._jsonl is not None:
            self._jsonl.write(json.dumps(frame_result_to_dict(result), separators=(",", ":")) + "\n")
            self._jsonl.flush()
        if self._mot is not None:
            lines = mot_lines(result)
            if lines:
                self._mot.write("\n".join(lines) + "\n")
                self._mot.flush()

    def close(self) -> None:
        """Close both files, then cut a line torn by a failed write (a full disk) back to its start."""
        try:
            for fh in (self._jsonl, self._mot):
                if fh is not None:
                    with contextlib.suppress(OSError):  # the flush of a full disk: the tail is cut below
                        fh.close()
        finally:
            self._jsonl = self._mot = None
            for p in self.paths:
                truncate_torn_tail(p)


def truncate_torn_tail(path: Path) -> int:
    """Cut ``path`` back to just after its last newline; the number of bytes removed (0 if whole).

    Needs no free space (truncation only frees blocks), so it works on the disk that filled up.
    """
    try:
        with open(path, "rb+") as fh:
            size = fh.seek(0, os.SEEK_END)
            pos, tail = size, b""
            while pos > 0:
                step = min(4096, pos)
                fh.seek(pos - step)
                tail = fh.read(step)
                nl = tail.rfind(b"\n")
                if nl >= 0:
                    keep = pos - step + nl + 1
                    break
                pos -= step
            else:
                keep = 0
            if keep < size:
                fh.truncate(keep)
            return size - keep
    except FileNotFoundError:
        return 0
