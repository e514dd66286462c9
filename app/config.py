"""``AppConfig``: the whole application's configuration, one section per stage.

``configs/default.yaml`` holds the defaults (a real camera's); a profile from ``configs/profiles/``
goes over them (``app.profiles``), a user's ``--config FILE`` over that and command-line flags over
all. Every section is a :class:`StrictModel`, so a typo is an error that
names the key. Relative model paths are resolved against the repository root, so the same config
works from any working directory.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any, Literal

from pydantic import Field, ValidationInfo, field_validator

from app.config_loading import StrictModel, deep_merge, read_yaml, validate
from app.errors import ConfigError
from app.profiles import choose_profile, profile_path
from app.sinks.ground_config import FoxgloveConfig, StreamConfig
from app.sinks.video_sink import fourcc_problem, video_name_problem
from app.sinks.zenoh_config import ZenohConfig
from mavlink_bridge.config import MavlinkConfig
from perception.classification.config import ClassifierConfig
from perception.detection.config import DetectorConfig
from perception.egomotion.config import EgoMotionConfig
from perception.geometry.config import GeometryConfig
from perception.tracking.config import TrackerConfig

REPO_ROOT = Path(__file__).resolve().parents[1]
DEFAULT_CONFIG_PATH = REPO_ROOT / "configs" / "default.yaml"


class SourceConfig(StrictModel):
    """Where frames come from (``spec``) and how to interpret them."""

    spec: str = Field(
        "sim:M2", description="video file | camera index | rtsp/http/gstreamer url | sim:<name>"
    )
    modality: Literal["auto", "rgb", "ir"] = Field(
        "auto",
        description="what the camera sees: 'rgb' colour or 'ir' thermal (picks the models and tuning); "
        "'auto': 'ir' when the first frame is grey, else 'rgb' (sim: sources render 'rgb')",
    )
    telemetry: str | None = Field(
        None, description="telemetry.csv or the flight's MAVLink .tlog beside a recorded video"
    )
    telemetry_offset_s: float = Field(
        0.0, allow_inf_nan=False, description="telemetry time at the video's first frame (seconds)"
    )
    hfov_rad: float = Field(0.6, gt=0.0, lt=3.14, description="camera horizontal FOV when no camera.json")
    fps: float | None = Field(None, gt=0.0, description="override a video's frame rate; sim: render rate")
    # simulated sources
    sim_duration_s: float | None = Field(
        12.0, gt=0.0, description="sim: length of the scenario in seconds (null: the scenario's own)"
    )
    sim_width: int = Field(360, ge=32, description="sim: rendered frame width, pixels")
    sim_height: int = Field(360, ge=32, description="sim: rendered frame height, pixels")
    sim_seed: int = Field(0, description="sim: random seed of the scenario (targets' paths, noise)")
    sim_ir_image: Literal["thermal", "pseudo_ir"] = Field(
        "thermal",
        description="sim, modality ir: 'thermal' a rendered microbolometer image, 'pseudo_ir' the "
        "inverted, equalised grey of the RGB frame",
    )
    # The attitude handed to the pipeline with each simulated frame, as a real link delivers it
    # (sim_fixtures.sensor.AttitudeErrors); all 0: the exact attitude the frame was rendered with.
    sim_attitude_latency_s: float = Field(
        0.0, ge=0.0, le=1.0, allow_inf_nan=False, description="attitude sample this late"
    )
    sim_attitude_rate_hz: float = Field(
        0.0, ge=0.0, allow_inf_nan=False, description="latest sample of a stream at this rate (0: continuous)"
    )
    sim_attitude_noise_deg: float = Field(
        0.0, ge=0.0, le=10.0, allow_inf_nan=False, description="noise per sample, 1 sigma"
    )
    sim_fly_from_link: bool = Field(
        True,
        description="with a MAVLink link, a sim: source renders its camera from the link's ATTITUDE and "
        "GLOBAL_POSITION_INT (and gimbal, see sim_link_gimbal): SITL in the loop, its world anchored at the "
        "link's first position fix",
    )
    sim_link_gimbal: Literal["scenario", "link", "auto"] = Field(
        "scenario",
        description="flown by the link: 'scenario' a stabilised mount that tilts and pans as the scenario's "
        "camera does, on the vehicle's heading (its targets stay in view); 'link' the link's gimbal "
        "(fly it from the GCS); 'auto' the link's gimbal when the link reports one",
    )
    sim_link_altitude: Literal["follow", "anchor"] = Field(
        "follow",
        description="flown by the link: 'follow' keeps the scenario's world at the vehicle's height (targets "
        "stay in view whatever the altitude), 'anchor' fixes it at the first position fix",
    )
    sim_link_loop: bool = Field(
        True,
        description="flown by the link: start the scenario over when it ends (a live camera does not end)",
    )
    sim_link_wait_s: float = Field(
        30.0, gt=0.0, description="flown by the link: how long to wait for its first attitude and position"
    )
    # live sources
    live_queue_size: int = Field(1, ge=1, description="frames buffered by the capture thread (latest wins)")
    live_read_timeout_s: float = Field(2.0, gt=0.0, description="no frame for this long: the camera is gone")
    live_reconnect_s: float = Field(
        10.0, ge=0.0, description="keep reopening a lost camera/stream this long before stopping (0: never)"
    )


class OutputsConfig(StrictModel):
    """What the run writes under its output directory."""

    dir: str = Field(
        "runs", description="parent of the per-run directory runs/<time>/ when --out is not given"
    )
    video: bool = Field(
        True, description="write the annotated video (boxes, ids, classes) into the run directory"
    )
    video_name: str = Field(
        "annotated.mp4", description="file name of the annotated video in the run directory"
    )
    video_fourcc: str = Field(
        "mp4v", min_length=4, max_length=4, description="four-letter codec code of the annotated video"
    )
    draw_tentative: bool = Field(
        False, description="also draw tracks not yet confirmed (annotated video and live stream)"
    )
    jsonl: bool = Field(True, description="write tracks.jsonl: one JSON line of tracks per frame")
    mot: bool = Field(
        True, description="write mot.txt: the tracks in MOTChallenge text format (for TrackEval)"
    )
    async_queue: int = Field(64, ge=1, description="per-sink queue before drop-oldest starts")

    @field_validator("video_name", "video_fourcc")
    @classmethod
    def _video_writable(cls, v: str, info: ValidationInfo) -> str:
        problem = (video_name_problem if info.field_name == "video_name" else fourcc_problem)(v)
        if problem is not None:
            raise ValueError(problem)
        return v


class RuntimeConfig(StrictModel):
    """The loop around the stages."""

    max_frames: int | None = Field(
        None, ge=1, description="stop after this many frames (null: run to the end)"
    )
    progress: bool = Field(True, description="show a progress bar on the terminal")
    evaluate: bool = Field(
        True, description="score the run when it has ground truth (the simulator, or gt/gt.txt by a video)"
    )
    attitude_max_age_s: float = Field(
        0.2,
        gt=0.0,
        description="a frame farther than this (seconds) from the nearest attitude sample gets no attitude",
    )
    vehicle: str = Field("uav1", description="vehicle name in outputs and the Zenoh key prefix ({vehicle})")
    shed_load: bool = Field(
        True,
        description="on a live source, turn the detector's mirrored-frame pass (flip TTA) off while frames "
        "take longer than the camera's frame interval, and back on once they fit with it "
        "(app/runtime/load_shedding.py); files and the simulator always run it as configured",
    )
    overlap_egomotion: bool = Field(
        True,
        description="run the ego-motion stage on a worker thread while the detector runs on the same "
        "frame (the two are independent; the flow fills the cores the detector leaves idle between its "
        "parallel sections); the results are the same either way, only the frame time differs",
    )
    opencv_threads: int | None = Field(
        1,
        ge=1,
        description="OpenCV's worker threads for the whole process (cv2.setNumThreads); its pool busy-waits "
        "for work and then competes with onnxruntime's threads for the cores, so 1 runs each OpenCV call on "
        "the thread that makes it (the ego-motion worker beside the detector); null leaves OpenCV's own "
        "default of one per core",
    )


class ActiveProfile(StrictModel):
    """Which overlay of ``configs/profiles/`` went over ``configs/default.yaml``, and why (set by the
    loader from ``--profile``, a config file's ``profile`` key, or the source)."""

    name: str = Field("real", description="profile applied over configs/default.yaml")
    reason: str = Field("", description="why this profile is active")


class AppConfig(StrictModel):
    """The full configuration of ``eyeinsky run``."""

    profile: ActiveProfile = Field(
        ActiveProfile(), description="the profile overlay in effect (set by the loader)"
    )
    source: SourceConfig = Field(
        SourceConfig(), description="where frames come from: video, camera, stream or simulator"
    )
    egomotion: EgoMotionConfig = Field(
        EgoMotionConfig(), description="camera motion between frames, from attitude and optical flow"
    )
    detector: DetectorConfig = Field(DetectorConfig(), description="the ONNX object detector")
    tracker: TrackerConfig = Field(
        TrackerConfig(), description="the multi-object tracker (BYTE) and its policies"
    )
    classifier: ClassifierConfig = Field(
        ClassifierConfig(), description="what each track is (drone, bird, airplane, helicopter)"
    )
    geometry: GeometryConfig = Field(
        GeometryConfig(), description="range from class size and angular size, and geolocation"
    )
    mavlink: MavlinkConfig = Field(
        MavlinkConfig(), description="the MAVLink link to the autopilot and ground station"
    )
    zenoh: ZenohConfig = Field(ZenohConfig(), description="tracks, detections and video published on Zenoh")
    stream: StreamConfig = Field(StreamConfig(), description="the annotated video as an RTP/UDP H.264 stream")
    foxglove: FoxgloveConfig = Field(
        FoxgloveConfig(), description="run.mcap recording and the Foxglove live view"
    )
    outputs: OutputsConfig = Field(OutputsConfig(), description="files written into the run directory")
    runtime: RuntimeConfig = Field(
        RuntimeConfig(), description="the processing loop: frame limit, progress, attitude age"
    )


def resolve_repo_path(path: str | Path) -> Path:
    """A path from a config: absolute as given, relative to the repository root otherwise."""
    p = Path(path).expanduser()
    return p if p.is_absolute() else REPO_ROOT / p


def load_app_config(
    path: str | Path | None = None, overrides: dict[str, Any] | None = None, profile: str | None = None
) -> AppConfig:
    """Defaults, then a profile overlay, then ``path`` deep-merged over them, then ``overrides``.

    ``profile`` names an overlay in ``configs/profiles/``; None takes the file's ``profile`` key, else
    ``sim`` for a ``sim:`` source (as the file and the flags leave it) and ``real`` (nothing over the
    defaults) otherwise.

    Raises:
        ConfigError: naming the file and the dotted key of every invalid value.
    """
    data = read_yaml(DEFAULT_CONFIG_PATH)
    user = read_yaml(path) if path is not None else {}
    # A file may name its profile (--print-config and config.json write it): a resolved config
    # loads back under the profile it was resolved with. --profile still wins.
    in_file = user.pop("profile", None)
    if isinstance(in_file, dict):
        in_file = in_file.get("name")
    if in_file is not None and not isinstance(in_file, str):
        raise ConfigError(f"{path}: profile: need a profile name, got {in_file!r}")
    spec = deep_merge(deep_merge(data, user), overrides or {}).get("source", {})
    name, reason = choose_profile(profile, spec.get("spec") if isinstance(spec, dict) else None)
    if profile is None and in_file is not None:
        name, reason = in_file, f"named in {path}"
    overlay = profile_path(name)
    data = deep_merge(data, read_yaml(overlay))
    data["profile"] = {"name": name, "reason": reason}
    origin = str(overlay)
    validate(data, AppConfig, origin)  # a bad value in the overlay is blamed on it
    if path is not None:
        data = deep_merge(data, user)
        origin = str(path)
    cfg = validate(data, AppConfig, origin)
    if not overrides:
        return cfg
    # The file is validated on its own first: an error is then blamed on the file or on the flags,
    # whichever holds the bad value, and a flag cannot paper over a bad section (``runtime: 5``
    # with --no-progress would otherwise replace it by the flag's mapping).
    return validate(deep_merge(data, overrides), AppConfig, "command line")
