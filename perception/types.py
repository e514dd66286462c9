"""Typed data that flows between the pipeline stages.

Conventions used everywhere in the project (see ``perception/geometry/rotations.py``):

* Pixels: x to the right, y down, origin at the top-left corner of the top-left pixel;
  boxes are ``(x1, y1, x2, y2)`` floats in pixels of the frame they belong to.
* Camera frame: OpenCV optical frame, x right, y down, z along the optical axis.
* Vehicle body frame: FRD (x forward, y right, z down). Earth frame: NED.
* Angles in radians, times in seconds on the host's monotonic clock unless a field says otherwise.
"""

from __future__ import annotations

import enum
import math
from dataclasses import dataclass, field
from typing import Literal

import numpy as np

Modality = Literal["rgb", "ir"]
MotionCue = Literal["imu", "flow", "imu+flow", "identity"]
CLASS_NAMES: tuple[str, ...] = ("drone", "bird", "airplane", "helicopter")
UNKNOWN_LABEL = "unknown"


@dataclass(frozen=True)
class CameraIntrinsics:
    """Pinhole intrinsics of one camera, in pixels."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    @classmethod
    def from_hfov(cls, width: int, height: int, hfov_rad: float) -> CameraIntrinsics:
        """Square-pixel intrinsics with the principal point at the image centre."""
        if not (0.0 < hfov_rad < math.pi):
            raise ValueError(f"horizontal FOV must be in (0, pi) rad, got {hfov_rad}")
        f = (width / 2.0) / math.tan(hfov_rad / 2.0)
        return cls(fx=f, fy=f, cx=width / 2.0, cy=height / 2.0, width=width, height=height)

    @property
    def hfov_rad(self) -> float:
        """Horizontal field of view, radians (the inverse of :meth:`from_hfov`)."""
        return 2.0 * math.atan2(self.width / 2.0, self.fx)

    @property
    def K(self) -> np.ndarray:  # noqa: N802 - K is the standard name
        """3x3 camera matrix."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    def scaled_to(self, width: int, height: int) -> CameraIntrinsics:
        """Intrinsics of the same camera after resizing the image to ``width`` x ``height``."""
        sx, sy = width / self.width, height / self.height
        return CameraIntrinsics(self.fx * sx, self.fy * sy, self.cx * sx, self.cy * sy, width, height)


@dataclass
class Frame:
    """One image from a camera with its timing and geometry."""

    image: np.ndarray  # H x W x 3 uint8, BGR
    timestamp: float  # seconds, monotonic
    seq: int
    modality: Modality
    intrinsics: CameraIntrinsics
    source_id: str = "cam0"

    @property
    def height(self) -> int:
        return int(self.image.shape[0])

    @property
    def width(self) -> int:
        return int(self.image.shape[1])


@dataclass(frozen=True)
class Attitude:
    """Vehicle attitude (and gimbal attitude when one reports) at one instant.

    ``gimbal_q`` is a unit quaternion (w, x, y, z). How it composes with the vehicle attitude is
    ``gimbal_frame``: ``"body"`` means the quaternion rotates the vehicle body frame into the gimbal
    frame (ArduPilot servo mounts), ``"earth"`` means it is the gimbal attitude in NED with yaw
    absolute, ``"earth_yaw_vehicle"`` means roll/pitch are earth-referenced but yaw is relative to
    the vehicle heading (MAVLink's GIMBAL_DEVICE_FLAGS_YAW_IN_VEHICLE_FRAME).
    """

    timestamp: float
    roll: float
    pitch: float
    yaw: float
    rollspeed: float = 0.0
    pitchspeed: float = 0.0
    yawspeed: float = 0.0
    gimbal_q: tuple[float, float, float, float] | None = None
    gimbal_frame: Literal["body", "earth", "earth_yaw_vehicle"] = "body"

    def is_finite(self) -> bool:
        """True when every angle (and the gimbal quaternion, if any) is a finite number."""
        vals = [self.timestamp, self.roll, self.pitch, self.yaw]
        if self.gimbal_q is not None:
            vals.extend(self.gimbal_q)
        return all(math.isfinite(v) for v in vals)


@dataclass(frozen=True)
class VehiclePosition:
    """Vehicle position (WGS84) and NED velocity."""

    timestamp: float
    lat_deg: float
    lon_deg: float
    alt_m: float  # AMSL
    relative_alt_m: float = 0.0
    vn: float = 0.0
    ve: float = 0.0
    vd: float = 0.0


@dataclass(frozen=True)
class Homography:
    """3x3 map from previous-frame pixels to current-frame pixels."""

    matrix: np.ndarray
    source: MotionCue = "identity"
    inlier_ratio: float = 0.0

    @classmethod
    def identity(cls) -> Homography:
        return cls(np.eye(3), "identity", 0.0)


@dataclass
class Detection:
    """One detector output in pixels of the frame it came from."""

    box: np.ndarray  # (4,) float xyxy
    score: float
    class_id: int | None = None
    class_scores: np.ndarray | None = None
    embedding: np.ndarray | None = None

    @property
    def center(self) -> tuple[float, float]:
        return (float(self.box[0] + self.box[2]) / 2.0, float(self.box[1] + self.box[3]) / 2.0)


class TrackState(enum.StrEnum):
    """Life cycle of a track."""

    TENTATIVE = "tentative"
    CONFIRMED = "confirmed"
    LOST = "lost"
    REMOVED = "removed"


@dataclass(frozen=True)
class Bearing:
    """Direction to a target. Azimuth positive to the right / east, elevation positive up."""

    az_cam: float
    el_cam: float
    az_body: float
    el_body: float
    az_ned: float | None = None  # None when attitude is unknown
    el_ned: float | None = None
    angular_width: float = 0.0
    angular_height: float = 0.0


@dataclass(frozen=True)
class RangeEstimate:
    """Range from a per-class size prior: range = size / angular size."""

    range_m: float
    sigma_m: float
    prior_class: str


@dataclass(frozen=True)
class GeoPoint:
    """WGS84 position with 1-sigma horizontal uncertainty."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    sigma_m: float = 0.0


@dataclass
class Track:
    """A tracked object as the pipeline reports it."""

    track_id: int
    box: np.ndarray  # (4,) float xyxy
    score: float
    state: TrackState
    label: str = UNKNOWN_LABEL
    label_confidence: float = 0.0
    class_scores: dict[str, float] = field(default_factory=dict)
    class_locked: bool = False
    age: int = 0  # frames since creation
    hits: int = 0
    time_since_update: int = 0  # frames
    velocity: tuple[float, float] = (0.0, 0.0)  # px/s of the box centre
    bearing: Bearing | None = None
    range: RangeEstimate | None = None
    geo: GeoPoint | None = None

    @property
    def center(self) -> tuple[float, float]:
        return (float(self.box[0] + self.box[2]) / 2.0, float(self.box[1] + self.box[3]) / 2.0)


@dataclass(frozen=True)
class GTObject:
    """One ground-truth object in one frame (visible-extent box)."""

    frame: int  # 0-based frame index
    track_id: int
    class_name: str
    box: tuple[float, float, float, float]  # xyxy pixels
    distance_m: float | None = None
    visibility: float = 1.0


@dataclass
class FrameResult:
    """Everything the pipeline produced for one frame; what sinks consume."""

    frame: Frame
    tracks: list[Track]
    detections: list[Detection]
    homography: Homography
    attitude: Attitude | None = None
    position: VehiclePosition | None = None
    timings_ms: dict[str, float] = field(default_factory=dict)
    dropped_frames: int = 0
