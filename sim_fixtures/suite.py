"""The scenario builder: an entry of ``scenarios.yaml`` (sim_fixtures/scenario_table.py) to a ScenarioSpec.

The table says what a scenario holds (targets, classes, paths, camera motion, sensor, the thesis row);
this module turns an entry into a seeded scene. One random generator per (scenario, seed) is drawn
from in a fixed order: the view's heading, the background, the platform's vibration, the camera's own
track (follow) or pan phase, the targets in table order (a drone's path before its shape, any other
class's shape first), a follow camera's vibration, then the occluders.
"""

from __future__ import annotations

import functools
import math

import numpy as np

from perception.geometry.rotations import euler_to_matrix
from sim_fixtures.pose import PlatformMotion, Vibration
from sim_fixtures.raster import OCCLUDER_ID
from sim_fixtures.render import Scene, Target
from sim_fixtures.replay import SITL_LOG_DIR, AttitudeReplay, GimbalReplay
from sim_fixtures.scenario_table import Camera, Occluder, ScenarioEntry, TargetGroup, evaluate, load_table
from sim_fixtures.scene_parts import (
    crossing_path,
    follow_euler,
    loop_path,
    make_background,
    polar_path,
    rng_for,
    scatter_buildings,
    scatter_trees,
    stabilised_gimbal,
)
from sim_fixtures.sensor import Degradations
from sim_fixtures.shapes import TargetModel, tree_prims
from sim_fixtures.spec import ScenarioSpec
from sim_fixtures.trajectories import CrashPath, OffsetAlong, Path, SplinePath, Static


@functools.lru_cache(maxsize=1)
def scenario_table() -> dict[str, ScenarioEntry]:
    """The scenario table, loaded once per process (``scenarios.yaml`` plus ``$EYEINSKY_SCENARIOS``)."""
    return load_table()


def build(
    name: str, seed: int, width: int, height: int, hfov: float, duration_s: float | None
) -> ScenarioSpec:
    """Build the ScenarioSpec of scenario ``name`` of the table."""
    entry = scenario_table()[name]
    row = entry.row
    rng = rng_for(name, seed)
    dur = float(duration_s or entry.duration_s)
    vfov = 2 * math.atan(math.tan(hfov / 2) * height / width)
    bhalf = 0.8 * hfov / 2
    vhalf = 0.7 * vfov / 2
    yaw0 = float(rng.uniform(-math.pi, math.pi))
    bg, light = make_background(rng, ground=True)
    home = np.array([0.0, 0.0, -row.cam_alt_m])
    vib = Vibration.random(rng, 0.003)
    names = {**row.model_dump(), "duration_s": dur, "hfov": hfov, "bearing_half": bhalf, "cam_h_half": vhalf}
    meta: dict = {"table_3_3": row.model_dump()}
    view = _View(rng, seed, dur, yaw0, home, hfov, bhalf, vhalf, names)

    camera = _CameraBuilder(entry.camera, view, vib)
    targets: list[Target] = []
    for group in entry.targets:
        targets += _targets(group, view, camera, meta)
    platform = camera.platform([t.path for t, g in zip(targets, _groups_of(entry), strict=True) if g.aim])
    occluders: list = []
    for occ in entry.occluders:
        occluders += _occluders(occ, view)
    degr = Degradations(
        noise_sigma=entry.degradations.noise_sigma, motion_blur_s=entry.degradations.motion_blur_s
    )
    scene = Scene(bg, light, occluders, targets)
    return ScenarioSpec(name, entry.description, dur, platform, scene, degr, 30.0, meta)


def _groups_of(entry: ScenarioEntry) -> list[TargetGroup]:
    """The group of each target, in order (a crash pair is two targets)."""
    out = []
    for g in entry.targets:
        out += [g] * (2 if g.path.kind == "crash_pair" else g.count)
    return out


class _View:
    """What every part of a scenario draws on: the generator, the heading and the field of view."""

    def __init__(self, rng, seed, dur, yaw0, home, hfov, bhalf, vhalf, names) -> None:
        self.rng, self.seed, self.dur, self.yaw0, self.home = rng, seed, dur, yaw0, home
        self.hfov, self.bhalf, self.vhalf, self.names = hfov, bhalf, vhalf, names

    def num(self, value) -> float:
        return evaluate(value, self.names)


class _CameraBuilder:
    """The camera platform: its draws before the targets, and the platform once they exist."""

    def __init__(self, cam: Camera, v: _View, vib: Vibration) -> None:
        self.cam, self.v, self.vib = cam, v, vib
        self.bearings: np.ndarray | None = None
        self._followers = 0
        home, yaw0 = v.home, v.yaw0
        if cam.motion == "static":
            self.centre: Path = Static(home)
        elif cam.motion == "pan":
            if cam.track is not None:
                cpts = home + np.array(cam.track, float) @ np.array(euler_to_matrix(0, 0, yaw0)).T
                self.centre = SplinePath.constant_speed(cpts, v.num(cam.track_speed), t0=cam.track_t0)
            else:
                self.centre = Static(home)
            self.ph = float(v.rng.uniform(0, 2 * math.pi))
        elif cam.motion == "follow":
            length = cam.speed * (v.dur + 10) + 60
            pts = loop_path(v.rng, home, length, 30.0, 0.35, sharp=cam.sharp_turns)
            self.centre = SplinePath.constant_speed(pts, cam.speed, t0=-3.0)
        else:  # sitl_replay
            self.centre = Static(home)
            self._replay()

    def _replay(self) -> None:
        cam, v, home = self.cam, self.v, self.v.home
        n = v.names["drones"]
        log = SITL_LOG_DIR / f"{cam.log}.tlog"
        replay = AttitudeReplay(log, cam.log_start_s)
        if cam.logged_gimbal_pitch_offset_deg is not None:
            mount = GimbalReplay(
                log, cam.log_start_s, pitch_offset=math.radians(cam.logged_gimbal_pitch_offset_deg)
            )

            def euler(t: float, replay=replay, off=v.yaw0 - float(replay(0.0)[2])) -> np.ndarray:
                return replay(t) + np.array([0.0, 0.0, off])

            self._platform = PlatformMotion(
                position=lambda t: home, euler=euler, gimbal=mount, vibration=self.vib
            )
            if cam.bearings == "sweep":  # over the headings the camera visits, inside by half a view
                ts = np.arange(0.0, v.dur, 0.1)
                heading = np.array([replay(t)[2] - replay(0.0)[2] + mount(t)[2] for t in ts])
                lo, hi = heading.min() + v.hfov / 2, heading.max() - v.hfov / 2
                self.bearings = np.linspace(lo, hi, n)
            else:
                self.bearings = np.radians(tuple(cam.bearings_deg or ())[:n])
            return
        # The logged vehicle flies its own heading; turn it so the sweep's middle faces the view.
        y_mid = 0.5 * (replay.rpy[:, 2].min() + replay.rpy[:, 2].max())

        def euler(t: float, replay=replay, off=v.yaw0 - y_mid) -> np.ndarray:  # noqa: F811
            return replay(t) + np.array([0.0, 0.0, off])

        self._platform = PlatformMotion(
            position=lambda t: home,
            euler=euler,
            # Pitch held level by the mount (the log's own gimbal looks at the ground).
            gimbal=stabilised_gimbal(euler, None, lambda t: home, 0.03),
            vibration=self.vib,
        )
        y_lo, y_hi = replay.rpy[:, 2].min() - y_mid, replay.rpy[:, 2].max() - y_mid
        if cam.bearings == "sweep":  # spread over the swept sector, inside it by half a field of view
            self.bearings = np.linspace(y_lo + v.hfov / 2, y_hi - v.hfov / 2, n)
        else:  # one ahead of each leg of the square
            self.bearings = np.arange(n) * (math.pi / 2) + (replay(1.0)[2] - y_mid)

    def next_follower(self) -> int:
        """0, 1, 2, ...: each follow target's wobble seed is the scenario's seed plus this."""
        self._followers += 1
        return self._followers - 1

    def platform(self, aimed: list[Path]) -> PlatformMotion:
        """The platform, once the targets it pans after or follows (``aimed``) exist."""
        cam, v, home, yaw0 = self.cam, self.v, self.v.home, self.v.yaw0
        if cam.motion == "static":
            return PlatformMotion(
                position=lambda t: home,
                euler=lambda t: np.array([0.0, 0.0, yaw0]),
                gimbal=lambda t: np.array([0.0, 0.02, 0.0]),
                vibration=self.vib,
            )
        if cam.motion == "sitl_replay":
            return self._platform
        if cam.motion == "follow":
            lead = aimed[0]
            euler = follow_euler(self.centre, lead, 0.3, (cam.yaw_swing, cam.yaw_swing_period_s))
            return PlatformMotion(
                position=self.centre,
                euler=euler,
                gimbal=stabilised_gimbal(euler, lead, self.centre, 0.0, lag=0.3),
                vibration=Vibration.random(v.rng, 0.002),
            )
        pos, ph, amp1, amp2 = self.centre, self.ph, cam.pan_amplitude, cam.jitter_amplitude

        def aim(t: float, paths=aimed) -> np.ndarray:
            return np.mean([p(t) for p in paths], axis=0)

        def euler(t: float, ph=ph, amp1=amp1, amp2=amp2, aim=aim) -> np.ndarray:
            # The operator pans after the drones with a lag and overshoot, so they drift through the view.
            d = aim(t - 1.2) - pos(t)
            y = math.atan2(d[1], d[0]) + amp1 * math.sin(2 * math.pi * t / 11.0 + ph)
            y += amp2 * math.sin(2 * math.pi * t / 4.3)
            return np.array([0.0, 0.0, y])

        def extra(t: float, ph=ph) -> tuple[float, float]:
            return 0.06 * math.sin(2 * math.pi * t / 9.0 + ph), 0.0

        return PlatformMotion(
            position=lambda t, pos=pos: pos(t),
            euler=euler,
            gimbal=stabilised_gimbal(euler, aim, pos, 0.0, lag=1.2, extra=extra),
            vibration=self.vib,
        )


def _model(group: TargetGroup, rng: np.random.Generator) -> TargetModel:
    if group.cls == "drone":
        m = TargetModel.random("drone", rng, group.size_m)
        if m.variant == 3:  # quadcopters only: the fixed wing is re-drawn
            m.variant = int(rng.integers(0, 3))
            m.size_m = group.size_m or float(rng.uniform(0.35, 0.8))
        return m
    m = TargetModel.random(group.cls, rng)
    if group.variant is not None:
        m.variant = group.variant
    if group.size_m is not None:
        m.size_m = group.size_m
    return m


def _targets(group: TargetGroup, v: _View, camera: _CameraBuilder, meta: dict) -> list[Target]:
    """The group's targets; a drone draws its path before its shape, other classes the shape first."""
    p, rng = group.path, v.rng
    if p.kind == "crash_pair":
        return _crash_pair(group, v, meta)
    out = []
    for k in range(group.count):
        model = None if group.cls == "drone" else _model(group, rng)
        if p.kind == "polar":
            bias = 0.0 if camera.bearings is None else float(camera.bearings[k])
            path: Path = polar_path(
                rng,
                camera.centre,
                v.dur,
                v.yaw0,
                v.num(p.bearing_half),
                v.num(p.r_min),
                v.num(p.r_max),
                v.num(p.dh_max),
                v.vhalf,
                leg_s=p.leg_s,
                bearing_bias=bias,
                min_height=p.min_height,
            )
        elif p.kind == "crossing":
            path = crossing_path(v.home, v.yaw0, p.distance_m, p.speed_m_s, v.dur, rng, p.height_m, v.hfov)
        else:  # follow: ahead of the camera on its own track
            speed = camera.cam.speed
            path = OffsetAlong(
                camera.centre,
                v.num(p.lead_m) / speed,
                np.array([0.0, 0.0, -p.height_m]),
                wobble=p.wobble,
                seed=v.seed + camera.next_follower(),
            )
        out.append(Target(group.id + k, model if model is not None else _model(group, rng), path))
    return out


def _crash_pair(group: TargetGroup, v: _View, meta: dict) -> list[Target]:
    """Two drones converging from either side onto a point ahead, colliding and falling."""
    p, rng, yaw0 = group.path, v.rng, v.yaw0
    t_c = p.crash_at * v.dur
    meet = v.home + np.array([p.meet_m * math.cos(yaw0), p.meet_m * math.sin(yaw0), 0.0])
    out = []
    for k in range(2):
        side = -1 if k == 0 else 1
        perp = np.array([-math.sin(yaw0), math.cos(yaw0), 0.0])
        along = np.array([math.cos(yaw0), math.sin(yaw0), 0.0])
        start = meet + side * perp * 5 + along * float(rng.uniform(-3, 10))
        wp_t = np.array([-2.0, 0.3 * t_c, 0.7 * t_c, t_c, t_c + 2.0])
        mid = meet + side * perp * 4 + along * float(rng.uniform(-5, 5))
        wps = np.stack([start + side * perp * 2, start, mid, meet, meet - side * perp * 3])
        path = CrashPath(SplinePath(wp_t, wps), t_c, ground_z=0.0)
        out.append(Target(group.id + k, _model(group, rng), path))
    meta["crash_time_s"] = t_c
    return out


def _occluders(occ: Occluder, v: _View) -> list:
    rng, yaw0 = v.rng, v.yaw0
    ground = v.home * np.array([1, 1, 0])
    if occ.kind == "flanking_trees":
        prims = []
        for k, side in enumerate((-1.0, 1.0)):
            b = yaw0 + side * v.bhalf * float(rng.uniform(occ.spread_min, occ.spread_max))
            r = float(rng.uniform(occ.r_min, occ.r_max))
            base = np.array([r * math.cos(b), r * math.sin(b), 0.0])
            h = float(rng.uniform(v.num(occ.h_min), v.num(occ.h_max)))
            prims += tree_prims(base, h, rng, OCCLUDER_ID + (occ.first_id or 0) + k)
        return prims
    if occ.kind == "trees":
        return scatter_trees(
            rng,
            ground,
            occ.count,
            occ.r_min,
            occ.r_max,
            None if occ.spread is None else yaw0,
            math.pi if occ.spread is None else occ.spread,
            (v.num(occ.h_min), v.num(occ.h_max)),
            first_id=occ.first_id or 0,
        )
    return scatter_buildings(
        rng,
        ground,
        occ.count,
        occ.r_min,
        occ.r_max,
        3000 if occ.first_id is None else occ.first_id,
        h_max=v.num(occ.h_max),
    )
