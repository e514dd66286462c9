"""A scenario whose camera is flown by a live autopilot link (SITL in the loop).

The scenario keeps its world and its targets' motion; its camera is put where the link says the
vehicle is (GLOBAL_POSITION_INT) and pointed as the link says (ATTITUDE, and with ``gimbal="link"``
or ``"auto"`` the link's gimbal). The world is anchored at the link's first position fix: that fix becomes the
scenario camera's starting point, and the world is turned about the vertical so that the camera's
heading at that moment is the scenario's starting heading. Every target then has a true position
around the link's home, where geolocations, ADS-B and obstacle messages should put it.

Vertically, ``altitude="follow"`` (the default) keeps the world at the vehicle's height: the camera
stays at the scenario's own altitude above its targets whatever the pilot climbs to, so the
targets stay in view (their true altitude moves with the vehicle); ``"anchor"`` fixes the world at
the first fix, so climbing N m lifts the camera N m above the scenario's targets.

With ``gimbal="scenario"`` (the default), or ``"auto"`` and no gimbal on the link, the camera is on
a stabilised mount riding on the vehicle: it tilts as the scenario's own camera does and pans by as
much as that camera turns from its start, added to the vehicle's heading from the link.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from perception.geometry.rotations import (
    R_GIMBAL_FROM_CAM,
    camera_rotation,
    euler_to_matrix,
    matrix_to_euler,
    matrix_to_quat,
)
from perception.types import Attitude, VehiclePosition
from sim_fixtures.pose import EARTH_RADIUS_M
from sim_fixtures.raster import Camera
from sim_fixtures.scenario import Scenario, SimFrame

GimbalSource = Literal["auto", "link", "scenario"]
AltitudeMode = Literal["follow", "anchor"]


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _heading(R_ned_from_cam: np.ndarray) -> float:  # noqa: N803
    axis = R_ned_from_cam[:, 2]  # the optical axis in NED
    return math.atan2(axis[1], axis[0])


@dataclass(frozen=True)
class Anchor:
    """Where the scenario's world sits on the link's map."""

    lat_deg: float
    lon_deg: float
    alt_m: float
    p0: np.ndarray  # scenario NED of the camera at t = 0 (the link's first fix)
    turn: float  # rad about down: scenario NED = Rz(turn) @ link NED (relative to the first fix)

    def to_scene(self, lat: float, lon: float, alt: float) -> np.ndarray:
        """Scenario NED of a WGS84 point (flat earth around the anchor)."""
        n = math.radians(lat - self.lat_deg) * EARTH_RADIUS_M
        e = math.radians(lon - self.lon_deg) * EARTH_RADIUS_M * math.cos(math.radians(self.lat_deg))
        return self.p0 + _rz(self.turn) @ np.array([n, e, -(alt - self.alt_m)])

    def to_geodetic(self, p_scene: np.ndarray) -> tuple[float, float, float]:
        """WGS84 of a scenario NED point."""
        n, e, d = _rz(-self.turn) @ (np.asarray(p_scene, float) - self.p0)
        lat = self.lat_deg + math.degrees(n / EARTH_RADIUS_M)
        lon = self.lon_deg + math.degrees(e / (EARTH_RADIUS_M * math.cos(math.radians(self.lat_deg))))
        return lat, lon, self.alt_m - d


class _PosedScenario(Scenario):
    """The scenario rendered from a camera set per frame (``pose``) instead of its own platform."""

    pose: Camera | None = None

    def camera_at(self, t: float) -> Camera:
        return self.pose if self.pose is not None else super().camera_at(t)


class FlownScenario:
    """Renders ``scenario`` from a link's attitude and position (see the module docstring)."""

    def __init__(
        self, scenario: Scenario, gimbal: GimbalSource = "scenario", altitude: AltitudeMode = "follow"
    ) -> None:
        posed = object.__new__(_PosedScenario)
        posed.__dict__.update(scenario.__dict__)
        # Blur and rolling shutter sample the camera's own motion over time, which a live pose lacks.
        posed.degradations = dataclasses.replace(
            scenario.degradations, motion_blur_s=0.0, rolling_shutter_s=0.0
        )
        self.scenario = posed
        self.gimbal = gimbal
        self.altitude = altitude
        self.anchor: Anchor | None = None
        self._vehicle_alt: float | None = None  # AMSL of the last rendered pose
        self._scene_heading0 = _heading(camera_rotation(posed.attitude_at(0.0)))

    def uses_link_gimbal(self, att: Attitude) -> bool:
        """Whether the camera takes the link's gimbal (else the scenario's mount)."""
        return self.gimbal == "link" or (self.gimbal == "auto" and att.gimbal_q is not None)

    def mount_pan(self, t_scene: float) -> float:
        """The scenario mount's pan from the vehicle's heading at scene time ``t_scene`` (rad)."""
        return _heading(camera_rotation(self.scenario.attitude_at(t_scene))) - self._scene_heading0

    def camera_attitude(self, att: Attitude, t_scene: float) -> Attitude:
        """The link's attitude with the gimbal the camera really has, body-relative: the link's own, or
        a stabilised mount that tilts as the scenario's camera does and pans by as much as it turns
        from its start, on top of the vehicle's heading (so a scenario's targets stay in view)."""
        if self.uses_link_gimbal(att):
            return att
        R_scen = camera_rotation(self.scenario.attitude_at(t_scene)) @ R_GIMBAL_FROM_CAM.T  # noqa: N806
        _, tilt, _ = matrix_to_euler(R_scen)
        pan = self.mount_pan(t_scene)
        R_body = euler_to_matrix(att.roll, att.pitch, att.yaw)  # noqa: N806
        R_gimbal = euler_to_matrix(0.0, tilt, att.yaw + pan)  # noqa: N806
        q = matrix_to_quat(R_body.T @ R_gimbal)
        return dataclasses.replace(att, gimbal_q=q, gimbal_frame="body")

    def set_anchor(self, att: Attitude, pos: VehiclePosition) -> Anchor:
        """Anchor the world at this fix and heading (the first one the link gives)."""
        sc = self.scenario
        p0 = np.asarray(sc.spec.platform.position(0.0), float)
        turn = _heading(camera_rotation(sc.attitude_at(0.0))) - _heading(camera_rotation(att))
        self.anchor = Anchor(pos.lat_deg, pos.lon_deg, pos.alt_m, p0, turn)
        return self.anchor

    def render(self, index: int, att: Attitude, pos: VehiclePosition, modalities=("rgb",)) -> SimFrame:
        """Frame ``index`` (scene time index / fps) seen from the link's pose; ``att`` is the camera
        attitude (:meth:`camera_attitude`). The first call anchors the world."""
        if self.anchor is None:
            self.set_anchor(att, pos)
        a = self.anchor
        sc = self.scenario
        i = sc.intrinsics
        R = _rz(a.turn) @ camera_rotation(att)  # noqa: N806
        c = a.to_scene(pos.lat_deg, pos.lon_deg, pos.alt_m)
        if self.altitude == "follow":
            c[2] = a.p0[2]  # the world rides up and down with the vehicle
        self._vehicle_alt = pos.alt_m
        sc.pose = Camera(i.K, R, c, i.width, i.height)
        try:
            return sc.render_frame(index, modalities)
        finally:
            sc.pose = None

    def truth_geodetic(self, track_id: int, t_scene: float) -> tuple[float, float, float]:
        """Where target ``track_id`` is at scene time ``t_scene``, on the link's map."""
        if self.anchor is None:
            raise RuntimeError("not anchored yet: no frame was rendered")
        for tg in self.scenario.spec.scene.targets:
            if tg.track_id == track_id:
                lat, lon, alt = self.anchor.to_geodetic(tg.path(t_scene))
                if self.altitude == "follow" and self._vehicle_alt is not None:
                    alt += self._vehicle_alt - self.anchor.alt_m
                return lat, lon, alt
        raise KeyError(track_id)
