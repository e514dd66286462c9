"""Camera protocol v2 answers from the camera component (what QGC asks before it shows tracking)."""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass

from mavlink_bridge.mav import mavlink2

M = mavlink2
# Deprecated per-message request commands some GCS versions still send, mapped to the message.
LEGACY_REQUESTS = {
    M.MAV_CMD_REQUEST_CAMERA_INFORMATION: M.MAVLINK_MSG_ID_CAMERA_INFORMATION,
    M.MAV_CMD_REQUEST_CAMERA_SETTINGS: M.MAVLINK_MSG_ID_CAMERA_SETTINGS,
    M.MAV_CMD_REQUEST_STORAGE_INFORMATION: M.MAVLINK_MSG_ID_STORAGE_INFORMATION,
    M.MAV_CMD_REQUEST_CAMERA_CAPTURE_STATUS: M.MAVLINK_MSG_ID_CAMERA_CAPTURE_STATUS,
    M.MAV_CMD_REQUEST_VIDEO_STREAM_INFORMATION: M.MAVLINK_MSG_ID_VIDEO_STREAM_INFORMATION,
    M.MAV_CMD_REQUEST_VIDEO_STREAM_STATUS: M.MAVLINK_MSG_ID_VIDEO_STREAM_STATUS,
}


def _fixed(s: str, n: int) -> list[int]:
    b = s.encode("ascii", "replace")[: n - 1]
    return list(b) + [0] * (n - len(b))


def stream_type(url: str) -> int:
    """VIDEO_STREAM_TYPE from the URL scheme."""
    u = url.lower()
    if u.startswith("rtsp"):
        return M.VIDEO_STREAM_TYPE_RTSP
    if u.startswith(("udp", "rtp")):
        return M.VIDEO_STREAM_TYPE_RTPUDP
    if u.startswith("tcp"):
        return M.VIDEO_STREAM_TYPE_TCP_MPEG
    if u.startswith("http"):
        return M.VIDEO_STREAM_TYPE_WHEP
    return M.VIDEO_STREAM_TYPE_MPEG_TS


@dataclass(frozen=True)
class VideoStreamAdvert:
    """A video stream this camera serves, as VIDEO_STREAM_INFORMATION / _STATUS describe it.

    For RTP/UDP ``uri`` is the bare port: QGC turns it into ``udp://0.0.0.0:PORT`` (its VideoManager
    prefixes anything without ``udp://``; older versions prefix always), and plays RTP/UDP as H.264
    unless ``encoding`` says H.265.
    """

    uri: str
    stream_type: int = M.VIDEO_STREAM_TYPE_RTPUDP
    encoding: int = M.VIDEO_STREAM_ENCODING_H264
    bitrate_bps: int = 0
    width: int = 0
    height: int = 0
    fps: float = 0.0
    thermal: bool = False
    running: bool = True
    name: str = "eyeinsky"


def advert_from_url(url: str, thermal: bool) -> VideoStreamAdvert:
    """The advert for a stream served by something else (``mavlink.video_stream_url``)."""
    t = stream_type(url)
    enc = M.VIDEO_STREAM_ENCODING_H264 if t in (M.VIDEO_STREAM_TYPE_RTPUDP, M.VIDEO_STREAM_TYPE_RTSP) else 0
    return VideoStreamAdvert(uri=url, stream_type=t, encoding=enc, thermal=thermal)


class CameraInfo:
    """Builds the camera component's protocol v2 messages from the config and the run context."""

    def __init__(self, cfg) -> None:
        self.cfg = cfg
        self.width = 0
        self.height = 0
        self.fps = 0.0
        self.hfov_rad: float | None = None
        # The stream we serve (the app sets it when its RTP sink runs); else the configured URL.
        self.stream: VideoStreamAdvert | Callable[[], VideoStreamAdvert] | None = None

    def set_stream(self, advert: VideoStreamAdvert | Callable[[], VideoStreamAdvert] | None) -> None:
        """Advertise ``advert``, or what a function returns at each request (None: ``video_stream_url``)."""
        self.stream = advert

    def _advert(self) -> VideoStreamAdvert | None:
        if self.stream is not None:
            return self.stream() if callable(self.stream) else self.stream
        url = self.cfg.video_stream_url
        return advert_from_url(url, self.cfg.video_stream_thermal) if url else None

    def optics_mm(self) -> tuple[float, float, float]:
        """(focal length, sensor width, sensor height) in mm from the image size, HFOV and pixel pitch.

        Only the ratios are known from the intrinsics; ``camera_pixel_pitch_um`` sets the scale.
        All 0 before the video geometry is known.
        """
        if not (self.width and self.height and self.hfov_rad):
            return 0.0, 0.0, 0.0
        pitch_mm = float(getattr(self.cfg, "camera_pixel_pitch_um", 3.0)) / 1000.0
        fx_px = (self.width / 2.0) / math.tan(self.hfov_rad / 2.0)
        return fx_px * pitch_mm, self.width * pitch_mm, self.height * pitch_mm

    def set_video(self, width: int, height: int, fps: float, hfov_rad: float | None) -> None:
        """Remember the video geometry (from the sink's RunContext)."""
        self.width, self.height, self.fps, self.hfov_rad = int(width), int(height), float(fps), hfov_rad

    @property
    def flags(self) -> int:
        f = M.CAMERA_CAP_FLAGS_HAS_TRACKING_POINT | M.CAMERA_CAP_FLAGS_HAS_TRACKING_RECTANGLE
        if self._advert() is not None:
            f |= M.CAMERA_CAP_FLAGS_HAS_VIDEO_STREAM
        return f

    def message(self, msg_id: int, time_boot_ms: int):
        """The requested message, or None when this camera does not provide it."""
        c = self.cfg
        if msg_id == M.MAVLINK_MSG_ID_CAMERA_INFORMATION:
            focal, sensor_w, sensor_h = self.optics_mm()
            return M.MAVLink_camera_information_message(
                time_boot_ms,
                _fixed(c.camera_vendor, 32),
                _fixed(c.camera_model, 32),
                0,
                focal,
                sensor_w,
                sensor_h,
                self.width,
                self.height,
                0,
                self.flags,
                0,
                b"",
                0,
                0,
            )
        if msg_id == M.MAVLINK_MSG_ID_CAMERA_SETTINGS:
            return M.MAVLink_camera_settings_message(
                time_boot_ms, M.CAMERA_MODE_VIDEO, float("nan"), float("nan"), 0
            )
        if msg_id == M.MAVLINK_MSG_ID_CAMERA_CAPTURE_STATUS:
            return M.MAVLink_camera_capture_status_message(time_boot_ms, 0, 0, 0.0, 0, float("nan"), 0, 0)
        if msg_id == M.MAVLINK_MSG_ID_STORAGE_INFORMATION:
            # storage_count 0: this camera records nothing
            return M.MAVLink_storage_information_message(
                time_boot_ms, 0, 0, M.STORAGE_STATUS_NOT_SUPPORTED, 0.0, 0.0, 0.0, 0.0, 0.0, 0, b"", 0
            )
        if msg_id in (M.MAVLINK_MSG_ID_VIDEO_STREAM_INFORMATION, M.MAVLINK_MSG_ID_VIDEO_STREAM_STATUS):
            a = self._advert()
            if a is None:
                return None
            flags = M.VIDEO_STREAM_STATUS_FLAGS_RUNNING if a.running else 0
            if a.thermal:
                flags |= M.VIDEO_STREAM_STATUS_FLAGS_THERMAL
            hfov = int(round(math.degrees(self.hfov_rad))) if self.hfov_rad else 0
            w, h = (a.width, a.height) if a.width else (self.width, self.height)
            fps = a.fps or self.fps
            if msg_id == M.MAVLINK_MSG_ID_VIDEO_STREAM_STATUS:
                return M.MAVLink_video_stream_status_message(1, flags, fps, w, h, a.bitrate_bps, 0, hfov, 0)
            return M.MAVLink_video_stream_information_message(
                1,  # stream id: QGC asks for 0 (all), then for 1..count it has not got
                1,  # count
                a.stream_type,
                flags,
                fps,
                w,
                h,
                a.bitrate_bps,
                0,
                hfov,
                a.name.encode("ascii", "replace")[:31],
                a.uri.encode("utf-8")[:159],
                a.encoding,
                0,
            )
        return None
