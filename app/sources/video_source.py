"""A recorded video file: every frame in order, timestamps from the frame index and the file's rate."""

from __future__ import annotations

import json
import logging
import sys
from collections import deque
from collections.abc import Iterator
from pathlib import Path

import cv2

from app.errors import InputError
from app.sources.base import SourceInfo, SourceItem
from app.sources.modality_guess import RequestedModality, read_ahead, resolve_modality
from app.sources.mp4_boxes import missing_index_reason
from app.sources.stderr_capture import captured_stderr, native_reason
from perception.types import CameraIntrinsics, Frame, Modality

log = logging.getLogger(__name__)


def read_camera_json(path: Path) -> CameraIntrinsics | None:
    """Intrinsics from a ``camera.json`` (``width, height, fx, fy, cx, cy``) or ``None`` if absent."""
    if not path.is_file():
        return None
    try:
        d = json.loads(path.read_text())
        return CameraIntrinsics(
            fx=float(d["fx"]),
            fy=float(d["fy"]),
            cx=float(d["cx"]),
            cy=float(d["cy"]),
            width=int(d["width"]),
            height=int(d["height"]),
        )
    except (ValueError, KeyError, TypeError) as exc:
        raise InputError(f"{path}: invalid camera.json ({exc})") from None


class VideoFileSource:
    """Decodes a video file frame by frame.

    Frame ``i`` gets timestamp ``i / fps`` (seconds from the start of the video, the clock of a
    ``telemetry.csv`` recorded beside it). Intrinsics come from ``camera.json`` beside the video
    when there is one, else from ``hfov_rad``. A file that stops decoding early (truncated or
    corrupt) ends the stream with a warning; what was decoded so far is processed normally.
    """

    def __init__(
        self,
        path: str | Path,
        modality: RequestedModality = "rgb",
        *,
        hfov_rad: float = 0.6,
        fps: float | None = None,
    ) -> None:
        self.path = Path(path)
        if self.path.is_dir():
            raise InputError(f"{self.path}: is a directory, not a video file")
        if not self.path.is_file():
            raise InputError(f"{self.path}: video file not found")
        with captured_stderr() as native:
            self._cap = cv2.VideoCapture(str(self.path))
            ok, first = self._cap.read() if self._cap.isOpened() else (False, None)
        if not ok or first is None:
            self._cap.release()
            why = native_reason(native)
            no_index = missing_index_reason(self.path)
            if no_index is not None:
                ffmpeg = f" (FFmpeg: {why})" if why else ""
                raise InputError(f"{self.path}: cannot decode any frame: it is {no_index}{ffmpeg}")
            raise InputError(
                f"{self.path}: cannot decode any frame (not a video, or corrupt"
                + (f"; FFmpeg: {why})" if why else ")")
            )
        if native:  # opened after all: what FFmpeg said is a warning, and belongs on stderr as before
            print("\n".join(native), file=sys.stderr)
        self._first = first
        self._ahead: deque = deque()  # frames the modality guess read past the first, still to deliver
        modality, modality_reason = resolve_modality(
            modality, read_ahead(first, self._cap.read, self._ahead.append)
        )
        h, w = first.shape[:2]
        rate = fps or float(self._cap.get(cv2.CAP_PROP_FPS) or 0.0)
        if not (0.0 < rate < 1000.0):
            log.warning("%s: frame rate unknown, assuming 30 fps", self.path)
            rate = 30.0
        count = int(self._cap.get(cv2.CAP_PROP_FRAME_COUNT) or 0)
        K = read_camera_json(self.path.parent / "camera.json")  # noqa: N806
        no_json = K is None
        if K is None:
            K = CameraIntrinsics.from_hfov(w, h, hfov_rad)  # noqa: N806
        elif (K.width, K.height) != (w, h):
            K = K.scaled_to(w, h)  # noqa: N806
        self.warnings: list[str] = []
        gt = self.path.parent / "gt" / "gt.txt"  # `eyeinsky sim render` / MOTChallenge layout
        self.info = SourceInfo(
            name=str(self.path),
            modality=modality,
            fps=rate,
            intrinsics=K,
            live=False,
            num_frames=count if count > 0 else None,
            extra={
                **({"gt_path": str(gt)} if gt.is_file() else {}),
                "intrinsics_from": "source.hfov_rad: no camera.json beside the video"
                if no_json
                else "camera.json",
            },
            modality_reason=modality_reason,
        )
        self._modality: Modality = modality

    def __iter__(self) -> Iterator[SourceItem]:
        i = 0
        img = self._first
        while img is not None:
            frame = Frame(
                image=img,
                timestamp=i / self.info.fps,
                seq=i,
                modality=self._modality,
                intrinsics=self.info.intrinsics,
                source_id="cam0",
            )
            yield SourceItem(frame=frame)
            i += 1
            if self._ahead:
                img = self._ahead.popleft()
            else:
                ok, img = self._cap.read()
                if not ok:
                    img = None
        expected = self.info.num_frames
        if expected is not None and i < expected:
            msg = f"{self.path}: video ended after {i} of {expected} frames (truncated or corrupt file)"
            log.warning(msg)
            self.warnings.append(msg)

    def close(self) -> None:
        """Release the decoder."""
        self._cap.release()
