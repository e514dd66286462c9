"""Configuration of the ground-station outputs: the live RTP/UDP video and Foxglove (record and live view)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field, field_validator

from app.config_loading import StrictModel

# Setting this environment variable to 1 turns the stream's "auto" off (the test suite does, so
# parallel test runs never send to 5600); an explicit ``enabled: true`` still streams.
NO_STREAM_ENV = "EYEINSKY_NO_STREAM"


class StreamConfig(StrictModel):
    """The annotated video as H.264 over RTP/UDP, what QGC's "UDP h.264" source and the camera advert play."""

    enabled: Literal["auto"] | bool = Field(
        "auto",
        description="auto: on for live and simulated sources, off for video files (--stream / --no-stream)",
    )
    host: str = Field("127.0.0.1", min_length=1, description="where the ground station listens")
    port: int = Field(5600, ge=1, le=65535, description="UDP port (QGC's default UDP h.264 port is 5600)")
    bitrate_kbps: int = Field(2000, ge=50, le=50000, description="H.264 target bitrate, kbit/s")
    keyframe_interval_s: float = Field(
        1.0, gt=0.0, le=10.0, description="seconds between keyframes (a ground station joins at the next)"
    )
    mtu: int = Field(1200, ge=200, le=65000, description="largest RTP packet, bytes")
    queue_size: int = Field(
        4, ge=1, le=256, description="frames waiting for the encoder; the oldest is dropped"
    )
    pace: Literal["auto"] | bool = Field(
        "auto",
        description="send at the source's frame rate, not as fast as it is processed (auto: files and sim)",
    )
    advertise: bool = Field(
        True, description="advertise this stream in the MAVLink camera's VIDEO_STREAM_INFORMATION"
    )


class FoxgloveConfig(StrictModel):
    """Foxglove outputs: the run.mcap record (on by default) and a live WebSocket server (opt-in)."""

    mcap: bool = Field(True, description="write run.mcap in the run directory (--no-mcap turns it off)")
    mcap_name: str = Field(
        "run.mcap", min_length=1, description="file name of the record in the run directory"
    )
    mcap_video: bool = Field(True, description="the annotated picture as H.264 CompressedVideo in run.mcap")
    websocket: bool = Field(False, description="serve a Foxglove WebSocket live view (--foxglove)")
    host: str = Field("127.0.0.1", min_length=1, description="WebSocket server address")
    port: int = Field(8765, ge=0, le=65535, description="WebSocket server port (0: any free port)")
    bitrate_kbps: int = Field(1500, ge=50, le=50000, description="H.264 bitrate of the Foxglove video")
    keyframe_interval_s: float = Field(1.0, gt=0.0, le=10.0, description="seconds between keyframes")
    queue_size: int = Field(8, ge=1, le=256, description="live frames waiting; the oldest is dropped")

    @field_validator("mcap_name")
    @classmethod
    def _plain_mcap_name(cls, v: str) -> str:
        if "/" in v or "\\" in v or v.startswith(".") or not v.endswith(".mcap"):
            raise ValueError("a plain file name ending in .mcap, inside the run directory")
        return v
