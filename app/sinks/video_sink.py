"""Annotated MP4: each tracked object's box, ID, class label, class and detection confidence.

This is the thesis's functional requirement 1.3.1 ("an annotated video output containing
visualized bounding boxes, predicted class labels, confidence scores, and tracking IDs").
"""

from __future__ import annotations

import os
from pathlib import Path

import cv2

from app.errors import ConfigError
from app.sinks.base import RunContext
from app.sinks.overlay import annotate
from app.sinks.video_writer import CRASH_TOLERANT_EXTENSIONS, FragmentedVideoWriter, encoder_for
from perception.types import FrameResult

# Containers OpenCV's FFmpeg writer picks from the extension; anything else it cannot write.
VIDEO_EXTENSIONS = (".avi", ".m4v", ".mkv", ".mov", ".mp4")


class VideoSink:
    """Writes the annotated video to a hidden temporary file and renames it into place on close.

    An MP4 is only playable once its index is written at ``release``; writing under a temporary
    name means the final name never holds a half-written file, and ``close`` (which the run calls
    on normal end, SIGINT and SIGTERM alike) finalises whatever was written. ``filename`` may name
    a subdirectory of the run directory; it is created.
    """

    name = "video"

    def __init__(
        self, filename: str = "annotated.mp4", fourcc: str = "mp4v", draw_tentative: bool = False
    ) -> None:
        self._filename = filename
        self._fourcc = fourcc
        self._draw_tentative = draw_tentative
        self._writer: cv2.VideoWriter | None = None
        self._size: tuple[int, int] | None = None
        self._fps = 30.0
        self.path: Path | None = None
        self._tmp: Path | None = None
        self._failed: str | None = None
        self.frames_written = 0

    def open(self, ctx: RunContext) -> None:
        """Check that OpenCV can write this codec into this container, before the first frame.

        Raises:
            ConfigError: naming ``outputs.video_name`` (not a video file name) or
                ``outputs.video_fourcc`` (a codec OpenCV cannot write into that container).
        """
        if ctx.out_dir is None:
            raise ValueError("VideoSink needs an output directory")
        for key, value, problem in (
            ("video_name", self._filename, video_name_problem(self._filename)),
            ("video_fourcc", self._fourcc, fourcc_problem(self._fourcc)),
        ):
            if problem is not None:
                raise ConfigError(f"outputs.{key}: {problem} (got {value!r})")
        self.path = ctx.out_dir / self._filename
        self.path.parent.mkdir(parents=True, exist_ok=True)
        # Beside the final file, so the rename at close stays within one directory.
        self._tmp = self.path.with_name(f".{self.path.stem}.part{self.path.suffix}")
        self._fps = ctx.fps if ctx.fps and ctx.fps > 0 else 30.0
        # Found here rather than at the first frame, on the sink's worker thread, where a failure
        # would only be logged and the run would end without its video.
        probe = cv2.VideoWriter(str(self._tmp), cv2.VideoWriter_fourcc(*self._fourcc), self._fps, (16, 16))
        usable = probe.isOpened()
        probe.release()
        self._tmp.unlink(missing_ok=True)
        if not usable:
            raise ConfigError(self._cannot_write(""))

    def _cannot_write(self, at: str) -> str:
        return (
            f"outputs.video_fourcc: OpenCV cannot write {self._fourcc!r} video{at} into a "
            f"{self.path.suffix} file (mp4v works with .mp4, MJPG with .avi)"
        )

    def _start(self, w: int, h: int) -> None:
        if self._crash_tolerant():
            # Fragmented MP4 / MKV straight under the final name: playable up to the last fragment
            # at any moment, so a SIGKILL or a full disk keeps what was written.
            try:
                self._writer = FragmentedVideoWriter(self.path, self._fourcc, self._fps, w, h)
            except Exception as exc:
                self._failed = self._cannot_write(f" at {w}x{h} ({type(exc).__name__}: {exc})")
                raise ConfigError(self._failed) from None
            self._size = (w, h)
            return
        writer = cv2.VideoWriter(str(self._tmp), cv2.VideoWriter_fourcc(*self._fourcc), self._fps, (w, h))
        if not writer.isOpened():
            writer.release()
            self._failed = self._cannot_write(f" at {w}x{h}")
            raise ConfigError(self._failed)
        self._writer, self._size = writer, (w, h)

    def _crash_tolerant(self) -> bool:
        return self.path.suffix.lower() in CRASH_TOLERANT_EXTENSIONS and encoder_for(self._fourcc) is not None

    def write(self, result: FrameResult) -> None:
        """Annotate ``result`` and append it to the video (the writer starts at the first frame's size).

        Raises:
            ConfigError: when OpenCV cannot write the video at this frame size (again on every
                later frame, without retrying).
        """
        if self._failed is not None:
            raise ConfigError(self._failed)
        img = annotate(result, self._draw_tentative)
        if self._writer is None:
            self._start(img.shape[1], img.shape[0])
        if (img.shape[1], img.shape[0]) != self._size:
            img = cv2.resize(img, self._size)
        self._writer.write(img)
        self.frames_written += 1

    def close(self) -> None:
        """Finalise the video and move it to its name; without a single frame there is no file."""
        if self._writer is not None and self._crash_tolerant():
            writer, self._writer = self._writer, None
            writer.close()
        elif self._writer is not None:
            self._writer.release()
            self._writer = None
            os.replace(self._tmp, self.path)


def video_name_problem(name: str) -> str | None:
    """Why ``name`` cannot be the annotated video's path inside the run directory; None if it can."""
    p = Path(name)
    if p.suffix.lower() not in VIDEO_EXTENSIONS or not p.stem:
        return f"not a video file name (end it in {', '.join(VIDEO_EXTENSIONS)})"
    if p.is_absolute() or ".." in p.parts:
        return "must be a relative path inside the run directory"
    return None


def fourcc_problem(fourcc: str) -> str | None:
    """Why ``fourcc`` is not a codec code ``cv2.VideoWriter_fourcc`` takes; None if it is one.

    Whether OpenCV can actually encode it into a given container is only known by trying
    (:meth:`VideoSink.open` does).
    """
    if len(fourcc) != 4 or not all(" " <= c <= "~" for c in fourcc):
        return "must be four printable ASCII characters, a codec code such as mp4v or MJPG"
    return None
