"""`source.modality: auto` (the default): a grey video runs as a thermal camera, a colour one as RGB,
decided from the first decoded frame; an explicit modality always wins."""

from __future__ import annotations

import json

import cv2
import numpy as np

from app.config import load_app_config
from app.runtime.session import run_session
from app.sources.live_source import LiveSource
from app.sources.memory import prerender_sim
from app.sources.modality_guess import chroma_of, resolve_modality
from app.sources.video_source import VideoFileSource

FRAMES = 8


def _clip(path, grey: bool):
    # A 320x256 clip as the dataset's thermal camera records it (grey in three channels), or in colour.
    src = prerender_sim("M2", "ir" if grey else "rgb", width=320, height=256, frames=FRAMES)
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 30.0, (320, 256))
    for item in src:
        img = item.frame.image
        if img.ndim == 2:
            img = cv2.cvtColor(img, cv2.COLOR_GRAY2BGR)
        w.write(img)
    w.release()
    return path


def test_the_decoded_grey_clip_is_grey_and_a_colour_clip_is_not(tmp_path):
    grey = VideoFileSource(_clip(tmp_path / "ir.mp4", grey=True), "auto")
    colour = VideoFileSource(_clip(tmp_path / "rgb.mp4", grey=False), "auto")
    try:
        assert grey.info.modality == "ir" and "grey" in grey.info.modality_reason
        assert colour.info.modality == "rgb" and "colour" in colour.info.modality_reason
        assert chroma_of(next(iter(grey)).frame.image).grey
    finally:
        grey.close()
        colour.close()


def test_an_explicit_modality_wins_over_the_guess(tmp_path):
    src = VideoFileSource(_clip(tmp_path / "ir.mp4", grey=True), "rgb")
    try:
        assert src.info.modality == "rgb"
    finally:
        src.close()
    assert resolve_modality("ir", [np.zeros((4, 4, 3), np.uint8) + [0, 90, 200]])[0] == "ir"


def test_a_single_channel_frame_is_thermal():
    rng = np.random.default_rng(0)
    assert resolve_modality("auto", [rng.integers(0, 255, (16, 16), dtype=np.uint8)])[0] == "ir"


def _blank_then(path, picture_grey: bool, blank: int = 5):
    # A camera that starts with black frames (or a thermal camera's closed shutter), then the picture.
    src = prerender_sim("M2", "ir" if picture_grey else "rgb", width=320, height=256, frames=FRAMES)
    w = cv2.VideoWriter(str(path), cv2.VideoWriter_fourcc(*"mp4v"), 30.0, (320, 256))
    for _ in range(blank):
        w.write(np.zeros((256, 320, 3), np.uint8))
    for item in src:
        img = item.frame.image
        w.write(cv2.cvtColor(img, cv2.COLOR_GRAY2BGR) if img.ndim == 2 else img)
    w.release()
    return path


def test_blank_first_frames_are_looked_past(tmp_path):
    for grey, want in ((True, "ir"), (False, "rgb")):
        src = VideoFileSource(_blank_then(tmp_path / f"{want}.mp4", grey), "auto")
        try:
            assert src.info.modality == want, src.info.modality_reason
            assert next(iter(src)).frame.image.max() == 0  # the run itself still starts at frame 0
        finally:
            src.close()


def test_frames_that_stay_blank_assume_rgb_and_say_so():
    modality, why = resolve_modality("auto", (np.zeros((8, 8, 3), np.uint8) for _ in range(100)))
    assert modality == "rgb" and "blank" in why


class _GreyCapture:
    def isOpened(self):  # noqa: N802 - OpenCV's name
        return True

    def read(self):
        return True, np.random.default_rng(1).integers(0, 255, (24, 32, 1), dtype=np.uint8).repeat(3, 2)

    def get(self, prop):
        return 0.0

    def release(self):
        pass


def test_a_live_grey_camera_is_thermal():
    src = LiveSource("cam", "auto", capture_factory=lambda s: _GreyCapture(), read_timeout_s=0.2)
    try:
        assert src.info.modality == "ir"
    finally:
        src.close()


def test_a_grey_video_with_no_flags_runs_the_thermal_models_and_says_so(tmp_path):
    clip = _clip(tmp_path / "flight.mp4", grey=True)
    cfg = load_app_config(
        None, {"source": {"spec": str(clip)}, "runtime": {"progress": False}, "outputs": {"video": False}}
    )
    assert cfg.source.modality == "auto"
    said: list[str] = []
    summary = run_session(cfg, tmp_path / "out", announce=said.append)
    assert said[0].startswith("modality: ir (auto: the picture is grey")
    fov = "camera: 320x256, horizontal FOV 34.4 deg"
    assert said[1] == f"{fov} (source.hfov_rad: no camera.json beside the video)"
    assert summary["source"]["modality"] == "ir"
    assert json.loads((tmp_path / "out" / "config.json").read_text())["source"]["modality"] == "ir"
    rows = [json.loads(x) for x in (tmp_path / "out" / "tracks.jsonl").read_text().splitlines()]
    # The thermal camera's detector input is the frame itself (RGB frames are halved first).
    assert {r["modality"] for r in rows} == {"ir"} and rows[0]["width"] == 320


def test_a_sim_source_renders_rgb_unless_told():
    from app.config import SourceConfig
    from app.sources.factory import open_source

    auto = open_source(SourceConfig(spec="sim:M2", modality="auto", sim_duration_s=1.0))
    told = open_source(SourceConfig(spec="sim:M2", modality="ir", sim_duration_s=1.0))
    try:
        assert auto.info.modality == "rgb" and "sim:" in auto.info.modality_reason
        assert told.info.modality == "ir"
    finally:
        auto.close()
        told.close()


class _BlankThenGreyCapture(_GreyCapture):
    def __init__(self):
        self.n = 0

    def read(self):
        self.n += 1
        if self.n <= 3:
            return True, np.zeros((24, 32, 3), np.uint8)
        if self.n > 6:
            return False, None
        return super().read()


def test_a_live_camera_that_starts_blank_is_judged_on_its_picture_and_loses_no_frame():
    src = LiveSource(
        "cam", "auto", capture_factory=lambda s: _BlankThenGreyCapture(), queue_size=16, read_timeout_s=0.1
    )
    try:
        assert src.info.modality == "ir"
        items = list(src)
        assert len(items) == 6 and src.dropped == 0  # the frames the guess read past still arrive
        assert [it.frame.image.max() == 0 for it in items[:4]] == [True, True, True, False]
    finally:
        src.close()
