"""Bearing, angular size, prior-based range and flat-earth geolocation of a tracked target."""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np

from perception.geometry.config import GeometryConfig
from perception.geometry.range_mixture import track_range
from perception.geometry.rotations import R_GIMBAL_FROM_CAM, camera_rotation, euler_to_matrix
from perception.geometry.size_filter import AngularSizeFilter
from perception.types import (
    UNKNOWN_LABEL,
    Attitude,
    Bearing,
    CameraIntrinsics,
    Frame,
    GeoPoint,
    RangeEstimate,
    Track,
    VehiclePosition,
)

EARTH_RADIUS_M = 6378137.0  # WGS84 equatorial radius; flat-earth offsets are local anyway


def pixel_ray(intr: CameraIntrinsics, u: float, v: float) -> np.ndarray:
    """Unit ray in the OpenCV camera frame through pixel (u, v) (corner-origin convention)."""
    r = np.array([(u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy, 1.0])
    return r / np.linalg.norm(r)


def az_el_cam(r: np.ndarray | tuple[float, float, float]) -> tuple[float, float]:
    """Azimuth (right +) and elevation (up +) of a camera-frame ray (x right, y down, z forward)."""
    return math.atan2(r[0], r[2]), math.atan2(-r[1], math.hypot(r[0], r[2]))


def az_el_frd(r: np.ndarray | tuple[float, float, float]) -> tuple[float, float]:
    """Azimuth (right/east +) and elevation (up +) of a ray in an FRD or NED frame."""
    return math.atan2(r[1], r[0]), math.atan2(-r[2], math.hypot(r[0], r[1]))


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    return math.atan2(float(np.linalg.norm(np.cross(a, b))), float(np.dot(a, b)))


def _ray(intr: CameraIntrinsics, u: float, v: float) -> tuple[float, float, float]:
    x, y = (u - intr.cx) / intr.fx, (v - intr.cy) / intr.fy
    n = math.sqrt(x * x + y * y + 1.0)
    return x / n, y / n, 1.0 / n


def _mat_vec(m: list[list[float]], r: tuple[float, float, float]) -> tuple[float, float, float]:
    return (
        m[0][0] * r[0] + m[0][1] * r[1] + m[0][2] * r[2],
        m[1][0] * r[0] + m[1][1] * r[1] + m[1][2] * r[2],
        m[2][0] * r[0] + m[2][1] * r[1] + m[2][2] * r[2],
    )


_GIMBAL_FROM_CAM = R_GIMBAL_FROM_CAM.tolist()


def _ray_angle(intr: CameraIntrinsics, u1: float, v1: float, u2: float, v2: float) -> float:
    """Angle between the rays through two pixels (plain floats: this runs per track)."""
    ax, ay = (u1 - intr.cx) / intr.fx, (v1 - intr.cy) / intr.fy
    bx, by = (u2 - intr.cx) / intr.fx, (v2 - intr.cy) / intr.fy
    cx, cy, cz = ay - by, bx - ax, ax * by - ay * bx  # a x b with a = (ax, ay, 1), b = (bx, by, 1)
    return math.atan2(math.sqrt(cx * cx + cy * cy + cz * cz), ax * bx + ay * by + 1.0)


def size_extent(w: float, h: float, measure: str) -> float:
    """The one extent of a ``w`` x ``h`` box that ``geometry.size_measure`` names and the size priors
    describe: the larger side, the mean of both, the diagonal or the width."""
    if measure == "max":
        return max(w, h)
    if measure == "mean":
        return 0.5 * (w + h)
    if measure == "diagonal":
        return math.hypot(w, h)
    if measure == "width":
        return w
    raise ValueError(f"unknown size measure {measure!r}")


def box_angular_extent(intr: CameraIntrinsics, box) -> tuple[float, float]:
    """Angular width and height (rad) of an xyxy pixel box, measured through its centre."""
    x1, y1, x2, y2 = (float(v) for v in box)
    cu, cv = (x1 + x2) / 2, (y1 + y2) / 2
    return _ray_angle(intr, x1, cv, x2, cv), _ray_angle(intr, cu, y1, cu, y2)


def _usable(att: Attitude | None) -> bool:
    if att is None or not att.is_finite():
        return False
    try:
        camera_rotation(att)
    except ValueError:
        return False
    return True


class TargetGeometry:
    """Adds bearing, range and geolocation to tracks."""

    def __init__(self, cfg: GeometryConfig | None = None) -> None:
        self.cfg = cfg or GeometryConfig()
        # annotate() runs once per track with the same attitude: rotations are cached per attitude.
        self._cached_att: Attitude | None = None
        self._cached_rot: tuple[list[list[float]], list[list[float]]] | None = None
        # Per-track state: one TargetGeometry serves one camera stream.
        self.size_filter = AngularSizeFilter(self.cfg.size_filter) if self.cfg.size_filter.enabled else None

    def _rotations(self, att: Attitude | None) -> tuple[list[list[float]], list[list[float]]] | None:
        """(R_ned_from_cam, R_body_from_cam) for a usable attitude, else None."""
        if att is None:
            return None
        if att is self._cached_att:
            return self._cached_rot
        rot = None
        if _usable(att):
            R_ned_from_cam = camera_rotation(att)  # noqa: N806
            R_ned_from_body = euler_to_matrix(att.roll, att.pitch, att.yaw)  # noqa: N806
            rot = (R_ned_from_cam.tolist(), (R_ned_from_body.T @ R_ned_from_cam).tolist())
        self._cached_att, self._cached_rot = att, rot
        return rot

    def annotate(
        self,
        track: Track,
        frame: Frame,
        attitude: Attitude | None,
        position: VehiclePosition | None,
    ) -> Track:
        """Fill ``track.bearing``, ``track.range`` and ``track.geo`` (in place) and return the track.

        Without a usable attitude the body bearing assumes a camera fixed along the body x axis
        and the NED bearing and geolocation are left None; without a position there is no geo.
        """
        intr = frame.intrinsics
        if (intr.width, intr.height) != (frame.width, frame.height):
            intr = intr.scaled_to(frame.width, frame.height)
        x1, y1, x2, y2 = (float(v) for v in track.box)
        cu, cv = (x1 + x2) / 2, (y1 + y2) / 2
        r_cam = _ray(intr, cu, cv)
        ang_w, ang_h = box_angular_extent(intr, (x1, y1, x2, y2))

        rot = self._rotations(attitude)
        r_ned: tuple[float, float, float] | None = None
        if rot is not None:
            r_ned = _mat_vec(rot[0], r_cam)
            r_body = _mat_vec(rot[1], r_cam)
        else:
            r_body = _mat_vec(_GIMBAL_FROM_CAM, r_cam)
        az_c, el_c = az_el_cam(r_cam)
        az_b, el_b = az_el_frd(r_body)
        az_n, el_n = az_el_frd(r_ned) if r_ned is not None else (None, None)
        track.bearing = Bearing(az_c, el_c, az_b, el_b, az_n, el_n, ang_w, ang_h)

        key = None
        if self.size_filter is not None:
            key = (track.track_id, frame.timestamp, track.time_since_update == 0)
        track.range = self.estimate_range(
            track.label, ang_w, ang_h, intr, track.class_scores, track.class_locked, key
        )
        track.geo = None
        if self.cfg.geolocate and r_ned is not None and track.range is not None and position is not None:
            track.geo = self.geolocate(position, r_ned, track.range)
        return track

    def estimate_range(
        self,
        label: str,
        ang_w: float,
        ang_h: float,
        intr: CameraIntrinsics,
        scores: Mapping[str, float] | None = None,
        locked: bool = False,
        filter_key: tuple[int, float, bool] | None = None,
    ) -> RangeEstimate | None:
        """Range = prior size / angular size, with prior and pixel errors combined in quadrature.

        ``range_model: mixture`` spreads it over the classes ``scores`` allow (``range_mixture``);
        ``top_label`` uses the label's prior alone. ``filter_key`` ``(track id, time s, measured)``
        routes the angular size through the per-track filter (``geometry.size_filter``) when on.
        """
        cfg = self.cfg
        theta = size_extent(ang_w, ang_h, cfg.size_measure)
        if not math.isfinite(theta) or theta < cfg.min_angular_size_rad:
            return None
        theta_sigma_rel = (cfg.box_sigma_px / max(intr.fx, 1e-9)) / theta
        if filter_key is not None and self.size_filter is not None:
            theta, theta_sigma_rel = self.size_filter.update(
                filter_key[0], filter_key[1], theta, theta_sigma_rel, filter_key[2]
            )
        if (
            cfg.range_model == "mixture"
            and cfg.size_priors
            and (label in cfg.size_priors or cfg.unknown_prior in cfg.size_priors)
        ):
            return track_range(label, scores or {}, locked, theta, theta_sigma_rel, cfg)
        if label in cfg.size_priors and label != UNKNOWN_LABEL:
            prior, sigma_rel, name = cfg.size_priors[label], cfg.size_priors[label].sigma_rel, label
        else:
            if cfg.unknown_prior not in cfg.size_priors:
                return None
            prior, sigma_rel, name = cfg.size_priors[cfg.unknown_prior], cfg.unknown_sigma_rel, UNKNOWN_LABEL
        # Exact for a target of the prior size seen face-on: extent subtends theta.
        rng = prior.size_m / (2.0 * math.tan(theta / 2.0))
        sigma = rng * math.hypot(sigma_rel, theta_sigma_rel)
        return RangeEstimate(range_m=rng, sigma_m=sigma, prior_class=name)

    def geolocate(
        self, position: VehiclePosition, r_ned: np.ndarray | tuple[float, float, float], rng: RangeEstimate
    ) -> GeoPoint | None:
        """Flat-earth NED offset of ``rng.range_m`` along ``r_ned`` from the vehicle position."""
        if not all(math.isfinite(v) for v in (position.lat_deg, position.lon_deg, position.alt_m)):
            return None
        n, e, d = (rng.range_m * float(c) for c in r_ned)
        lat0 = math.radians(position.lat_deg)
        lat = position.lat_deg + math.degrees(n / EARTH_RADIUS_M)
        lon = position.lon_deg + math.degrees(e / (EARTH_RADIUS_M * max(math.cos(lat0), 1e-6)))
        horiz = math.hypot(r_ned[0], r_ned[1])
        sigma = math.hypot(rng.sigma_m * horiz, rng.range_m * self.cfg.bearing_sigma_rad)
        return GeoPoint(lat_deg=lat, lon_deg=lon, alt_m=position.alt_m - d, sigma_m=sigma)
