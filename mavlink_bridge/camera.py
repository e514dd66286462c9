"""Camera protocol v2 answers from the camera component (what QGC asks before it shows tracking)."""

from __future__ import annotations

import math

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


class CameraInfo:
    """Builds the camera component's protocol v2 messages from the config and the run context."""

    def __init__(self, cfg) -> None:
        self.cfg = cfg
        self.width = 0
        self.height = 0
        self.fps = 0.0
        self.hfov_rad: float | None = None

    def set_video(self, width: int, height: int, fps: float, hfov_rad: float | None) -> None:
        """Remember the video geometry (from the sink's RunContext)."""
        self.width, self.height, self.fps, self.hfov_rad = int(width), int(height), float(fps), hfov_rad

    @property
    def flags(self) -> int:
        f = M.CAMERA_CAP_FLAGS_HAS_TRACKING_POINT | M.CAMERA_CAP_FLAGS_HAS_TRACKING_RECTANGLE
        if self.cfg.video_stream_url:
            f |= M.CAMERA_CAP_FLAGS_HAS_VIDEO_STREAM
        return f

    def message(self, msg_id: int, time_boot_ms: int):
        """The requested message, or None when this camera does not provide it."""
        c = self.cfg
        if msg_id == M.MAVLINK_MSG_ID_CAMERA_INFORMATION:
            return M.MAVLink_camera_information_message(
                time_boot_ms,
                _fixed(c.camera_vendor, 32),
                _fixed(c.camera_model, 32),
                0,
                0.0,
                0.0,
                0.0,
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
            url = c.video_stream_url
            if not url:
                return None
            flags = M.VIDEO_STREAM_STATUS_FLAGS_RUNNING
            if c.video_stream_thermal:
                flags |= M.VIDEO_STREAM_STATUS_FLAGS_THERMAL
            hfov = int(round(math.degrees(self.hfov_rad))) if self.hfov_rad else 0
            if msg_id == M.MAVLINK_MSG_ID_VIDEO_STREAM_STATUS:
                return M.MAVLink_video_stream_status_message(
                    1, flags, self.fps, self.width, self.height, 0, 0, hfov, 0
                )
            return M.MAVLink_video_stream_information_message(
                1,
                1,
                stream_type(url),
                flags,
                self.fps,
                self.width,
                self.height,
                0,
                0,
                hfov,
                b"eyeinsky",
                url.encode("utf-8")[:159],
                0,
                0,
            )
        return None
