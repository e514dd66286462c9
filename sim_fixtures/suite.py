"""The scenario suite, shaped after table 3.3 of the thesis (S1-S8, M1-M7) plus mixed-class X1-X3.

Table 3.3 (drones, description, camera altitude m, max/min distance m, max altitude difference m):
S1 1 simple motion 150 35/10 0; S2 1 altitude difference 150 35/10 10; S3 1 far away 150 85/10 12;
S4 2 simple motion 150 38/4 0; S5 2 altitude difference 150 38/8 11; S6 2 far away 150 93/11 12;
S7 2 minor occlusion 4.5 50/30 4.5; S8 2 crash 200 40/5 0; M1 1 rotating 200 55/6 6;
M2 2 rotating 200 65/6 10; M3 2 rotating 150 55/5 6; M4 1 follow 200 14/14 0;
M5 2 follow + rotating, low 15 20/20 0; M6 2 follow + rotating, low 25 15-25;
M7 2 follow, sharp turns 40 10-15.
Durations are shortened to 20-40 s (the thesis used 1-4.5 min).
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Callable

import numpy as np

from perception.geometry.rotations import euler_to_matrix, matrix_to_euler
from sim_fixtures.background import Background, GroundParams, SkyParams
from sim_fixtures.pose import PlatformMotion, Vibration
from sim_fixtures.raster import OCCLUDER_ID, Lighting
from sim_fixtures.render import Scene, Target
from sim_fixtures.sensor import Degradations
from sim_fixtures.shapes import TargetModel, building_prims, tree_prims
from sim_fixtures.spec import ScenarioSpec
from sim_fixtures.trajectories import CrashPath, OffsetAlong, Path, PolarAroundPath, SplinePath, Static

# name: (description, drones, cam alt, max dist, min dist, max alt diff, default duration s)
TABLE: dict[str, tuple[str, int, float, float, float, float, float]] = {
    "S1": ("Stationary, 1 drone, simple motion", 1, 150, 35, 10, 0, 30),
    "S2": ("Stationary, 1 drone, altitude difference", 1, 150, 35, 10, 10, 36),
    "S3": ("Stationary, 1 drone, far away, altitude difference", 1, 150, 85, 10, 12, 32),
    "S4": ("Stationary, 2 drones, simple motion (overlapping)", 2, 150, 38, 4, 0, 24),
    "S5": ("Stationary, 2 drones, altitude difference", 2, 150, 38, 8, 11, 34),
    "S6": ("Stationary, 2 drones, far away, altitude difference", 2, 150, 93, 11, 12, 40),
    "S7": ("Stationary, 2 drones, minor occlusion by trees, low camera", 2, 4.5, 50, 30, 4.5, 24),
    "S8": ("Stationary, 2 drones, crash", 2, 200, 40, 5, 0, 20),
    "M1": ("Moving, 1 drone, rotating camera", 1, 200, 55, 6, 6, 28),
    "M2": ("Moving, 2 drones, rotating camera", 2, 200, 65, 6, 10, 32),
    "M3": ("Moving, 2 drones, rotating and translating camera", 2, 150, 55, 5, 6, 28),
    "M4": ("Moving, 1 drone, follow simple", 1, 200, 14, 14, 0, 20),
    "M5": ("Moving, 2 drones, follow and rotating camera, low altitude", 2, 15, 20, 20, 0, 20),
    "M6": ("Moving, 2 drones, follow and rotating camera, low altitude", 2, 25, 25, 15, 0, 24),
    "M7": ("Moving, 2 drones, follow, sharp turns", 2, 40, 15, 10, 0, 40),
    "X1": ("Mixed: drone with birds nearby, low stationary camera over fields", 1, 30, 60, 8, 8, 25),
    "X2": ("Mixed: drones, a bird, a light aircraft and a far airliner", 2, 120, 70, 10, 10, 25),
    "X3": ("Mixed: drones, birds and a helicopter, panning camera", 2, 80, 60, 10, 8, 25),
    # Attitude replayed from the real ArduPilot SITL logs in sim_fixtures/sitl_logs (the ego-motion case).
    "T1": (
        "Replay: SITL yaw sweep 20 deg/s back and forth, 3 drones in the swept sector",
        3,
        60,
        60,
        20,
        6,
        24,
    ),
    "T2": (
        "Replay: SITL square with sharp turns (yaw rate to 71 deg/s, tilt to 30 deg), 4 drones",
        4,
        60,
        60,
        20,
        6,
        24,
    ),
    "T3": (
        "Replay: SITL gimbal moves (yaw steps of 45 and 114 deg, yaw-locked mount through a 180 deg "
        "turn, a look at the ground) during the yaw sweeps, 6 drones",
        6,
        60,
        60,
        20,
        6,
        40,
    ),
}
# T3: the drones' bearings from the camera's starting heading (deg), where the logged gimbal's steps
# and slews point the camera (it visits -107..+135 deg of it, sweep, step and lock included).
_T3_BEARINGS_DEG = (0.0, 12.0, 50.0, 95.0, -50.0, -95.0)
DESCRIPTIONS = {k: v[0] for k, v in TABLE.items()}


def _rng_for(name: str, seed: int) -> np.random.Generator:
    return np.random.default_rng([zlib.crc32(name.encode()), int(seed) & 0xFFFFFFFF])


def make_background(
    rng: np.random.Generator, ground: bool = True, cloud_cover: float | None = None, pano_width: int = 2048
) -> tuple[Background, Lighting]:
    """Random sky/ground appearance and the matching lighting."""
    sun_az = float(rng.uniform(0, 2 * math.pi))
    sun_el = float(rng.uniform(0.25, 1.1))
    zen = np.array([rng.uniform(160, 215), rng.uniform(95, 150), rng.uniform(30, 80)])
    hor = np.array([rng.uniform(220, 245), rng.uniform(205, 235), rng.uniform(185, 225)])
    cover = float(rng.uniform(0.35, 0.85)) if cloud_cover is None else cloud_cover
    sky = SkyParams(
        seed=int(rng.integers(0, 2**31)),
        sun_az=sun_az,
        sun_el=sun_el,
        cloud_cover=cover,
        zenith_bgr=tuple(zen.tolist()),
        horizon_bgr=tuple(hor.tolist()),
        cloud_drift_rad_s=float(rng.uniform(0.0005, 0.002)),
        width=pano_width,
    )
    gp = GroundParams(seed=int(rng.integers(0, 2**31)), palette=int(rng.integers(0, 3))) if ground else None
    vis = float(rng.uniform(3500, 9000))
    bg = Background(sky, gp, hor.astype(np.float32), visibility_m=vis)
    sun = np.array(
        [math.cos(sun_el) * math.cos(sun_az), math.cos(sun_el) * math.sin(sun_az), -math.sin(sun_el)]
    )
    return bg, Lighting(sun=sun, haze_bgr=hor.astype(np.float32), visibility_m=vis, ir_visibility_m=vis * 1.5)


def scatter_trees(
    rng: np.random.Generator,
    centre: np.ndarray,
    n: int,
    r_min: float,
    r_max: float,
    bearing: float | None = None,
    spread: float = math.pi,
    h_range=(5.0, 14.0),
    first_id: int = 0,
) -> list:
    """``n`` trees on the ground between ``r_min`` and ``r_max`` from ``centre`` (optionally in a sector)."""
    prims = []
    for k in range(n):
        r = float(np.sqrt(rng.uniform(r_min**2, r_max**2)))
        b = (
            float(rng.uniform(-math.pi, math.pi))
            if bearing is None
            else bearing + float(rng.uniform(-spread, spread))
        )
        base = centre + np.array([r * math.cos(b), r * math.sin(b), 0.0])
        base[2] = 0.0
        prims += tree_prims(base, float(rng.uniform(*h_range)), rng, OCCLUDER_ID + first_id + k)
    return prims


def scatter_buildings(
    rng: np.random.Generator,
    centre: np.ndarray,
    n: int,
    r_min: float,
    r_max: float,
    first_id: int = 3000,
    h_max: float = 18.0,
) -> list:
    """``n`` box buildings between ``r_min`` and ``r_max`` from ``centre``, at most ``h_max`` tall."""
    prims = []
    for k in range(n):
        r = float(rng.uniform(r_min, r_max))
        b = float(rng.uniform(-math.pi, math.pi))
        base = centre + np.array([r * math.cos(b), r * math.sin(b), 0.0])
        size = (float(rng.uniform(8, 25)), float(rng.uniform(8, 25)), float(rng.uniform(4, max(4.5, h_max))))
        prims += building_prims(base, size, float(rng.uniform(0, math.pi)), rng, OCCLUDER_ID + first_id + k)
    return prims


def polar_path(
    rng: np.random.Generator,
    centre: Path,
    duration: float,
    yaw0: float,
    bearing_half: float,
    r_min: float,
    r_max: float,
    dh_max: float,
    cam_h_half: float,
    leg_s: float = 5.0,
    bearing_bias: float = 0.0,
    min_height: float | None = None,
) -> PolarAroundPath:
    """Random smooth path around ``centre`` inside a bearing sector and a range/height band."""
    n = max(3, int(math.ceil(duration / leg_s)) + 2)
    times = np.linspace(-leg_s, duration + leg_s, n)
    rr = rng.uniform(r_min, r_max, n)
    bb = yaw0 + bearing_bias + rng.uniform(-bearing_half, bearing_half, n)
    lim = np.minimum(dh_max, rr * math.tan(cam_h_half))
    dh = rng.uniform(-1, 1, n) * lim
    if dh_max <= 0:
        dh = rng.uniform(-0.3, 0.3, n)
    if min_height is not None:  # stay above the ground (heights are relative to the camera)
        dh = np.maximum(dh, min_height)
    return PolarAroundPath(centre, times, rr, bb, dh)


def _follow_euler(pos: Callable, aim: Callable, lag: float = 0.25, yaw_osc: tuple[float, float] = (0.0, 1.0)):
    """Vehicle yaw towards ``aim`` (with lag), tilt from the vehicle's own acceleration."""

    def euler(t: float) -> np.ndarray:
        p = pos(t)
        q = aim(t - lag)
        d = q - p
        yaw = math.atan2(d[1], d[0]) + yaw_osc[0] * math.sin(2 * math.pi * t / yaw_osc[1])
        v = (pos(t + 0.05) - pos(t - 0.05)) / 0.1
        a = (pos(t + 0.1) - 2 * p + pos(t - 0.1)) / 0.01
        cy, sy = math.cos(yaw), math.sin(yaw)
        fwd_a = a[0] * cy + a[1] * sy
        lat_a = -a[0] * sy + a[1] * cy
        fwd_v = v[0] * cy + v[1] * sy
        pitch = -math.atan2(fwd_a, 9.81) - 0.012 * fwd_v
        roll = math.atan2(lat_a, 9.81)
        return np.array([roll, pitch, yaw])

    return euler


def _stabilised_gimbal(
    euler: Callable,
    aim: Callable | None,
    pos: Callable,
    pitch_bias: float = 0.0,
    lag: float = 0.25,
    extra: Callable | None = None,
):
    """Body-relative gimbal angles that hold the camera level (and pitched at ``aim``)."""

    def gimbal(t: float) -> np.ndarray:
        r, p, y = euler(t)
        Rb = euler_to_matrix(r, p, y)  # noqa: N806
        g_pitch = pitch_bias
        g_yaw = 0.0
        if aim is not None:
            d = aim(t - lag) - pos(t)
            g_pitch += math.atan2(-d[2], math.hypot(d[0], d[1]))
        if extra is not None:
            dp, dyaw = extra(t)
            g_pitch += dp
            g_yaw += dyaw
        Rd = euler_to_matrix(0.0, g_pitch, y + g_yaw)  # noqa: N806
        return np.array(matrix_to_euler(Rb.T @ Rd))

    return gimbal


def _loop_path(
    rng: np.random.Generator,
    start: np.ndarray,
    length: float,
    step: float,
    turn_sd: float,
    sharp: bool = False,
) -> SplinePath:
    pts = [start.copy()]
    heading = float(rng.uniform(0, 2 * math.pi))
    dist = 0.0
    while dist < length:
        if sharp:
            heading += float(rng.choice([-1, 1])) * float(rng.uniform(1.2, 1.9))
            seg = float(rng.uniform(25, 45))
            # Points just before and after the corner make a tight turn radius.
            p = pts[-1]
            pts.append(p + seg * np.array([math.cos(heading), math.sin(heading), 0.0]) * 0.08)
            pts.append(p + seg * np.array([math.cos(heading), math.sin(heading), 0.0]))
        else:
            heading += float(rng.normal(0, turn_sd))
            seg = step
            pts.append(pts[-1] + seg * np.array([math.cos(heading), math.sin(heading), 0.0]))
        dist += seg
    return np.array(pts)


def build(
    name: str, seed: int, width: int, height: int, hfov: float, duration_s: float | None
) -> ScenarioSpec:
    """Build the ScenarioSpec of suite scenario ``name``."""
    desc, n_drones, alt, dmax, dmin, dh_max, default_dur = TABLE[name]
    rng = _rng_for(name, seed)
    dur = float(duration_s or default_dur)
    vfov = 2 * math.atan(math.tan(hfov / 2) * height / width)
    bhalf = 0.8 * hfov / 2
    vhalf = 0.7 * vfov / 2
    yaw0 = float(rng.uniform(-math.pi, math.pi))
    low = alt < 50
    bg, light = make_background(rng, ground=True)
    occluders: list = []
    targets: list[Target] = []
    degr = Degradations(noise_sigma=1.5)
    home = np.array([0.0, 0.0, -alt])
    vib = Vibration.random(rng, 0.003)
    meta: dict = {
        "table_3_3": {
            "drones": n_drones,
            "cam_alt_m": alt,
            "max_dist_m": dmax,
            "min_dist_m": dmin,
            "max_alt_diff_m": dh_max,
        }
    }

    def drone(tid: int, path: Path, size: float | None = None, quad_only: bool = True) -> Target:
        m = TargetModel.random("drone", rng, size)
        if quad_only and m.variant == 3:
            m.variant = int(rng.integers(0, 3))
            m.size_m = size or float(rng.uniform(0.35, 0.8))
        return Target(tid, m, path)

    if name[0] == "S" or name == "X1" or name == "X2":
        centre = Static(home)
        platform = PlatformMotion(
            position=lambda t: home,
            euler=lambda t: np.array([0.0, 0.0, yaw0]),
            gimbal=lambda t: np.array([0.0, 0.02, 0.0]),
            vibration=vib,
        )
        if name in ("S1", "S2", "S3", "S5", "S6"):
            for k in range(n_drones):
                far = dmax if k == 0 or name not in ("S5", "S6") else 0.6 * dmax
                targets.append(
                    drone(k + 1, polar_path(rng, centre, dur, yaw0, bhalf, dmin, far, dh_max, vhalf))
                )
        elif name == "S4":
            # Two drones criss-crossing so that they overlap in the image.
            for k in range(n_drones):
                targets.append(
                    drone(
                        k + 1,
                        polar_path(
                            rng,
                            centre,
                            dur,
                            yaw0,
                            bhalf * 0.6,
                            dmin if k else 12,
                            dmax,
                            0.0,
                            vhalf,
                            leg_s=4.0,
                        ),
                    )
                )
        elif name == "S7":
            for k in range(n_drones):
                targets.append(
                    drone(
                        k + 1,
                        polar_path(
                            rng,
                            centre,
                            dur,
                            yaw0,
                            bhalf,
                            dmin,
                            dmax,
                            dh_max,
                            vhalf,
                            leg_s=6.0,
                            min_height=-2.5,
                        ),
                    )
                )
            # A few trees between the camera and the drones, and a treeline behind them.
            for k, side in enumerate((-1.0, 1.0)):
                b = yaw0 + side * bhalf * float(rng.uniform(0.35, 0.8))
                r = float(rng.uniform(22, 28))
                base = np.array([r * math.cos(b), r * math.sin(b), 0.0])
                occluders += tree_prims(base, float(rng.uniform(4.0, 6.0)), rng, OCCLUDER_ID + 200 + k)
            occluders += scatter_trees(rng, home, 40, 60, 140, yaw0, 0.7, (8.0, 16.0), first_id=100)
        elif name == "S8":
            t_c = 0.55 * dur
            meet = home + np.array([22 * math.cos(yaw0), 22 * math.sin(yaw0), 0.0])
            for k in range(2):
                side = -1 if k == 0 else 1
                perp = np.array([-math.sin(yaw0), math.cos(yaw0), 0.0])
                along = np.array([math.cos(yaw0), math.sin(yaw0), 0.0])
                start = meet + side * perp * 5 + along * float(rng.uniform(-3, 10))
                wp_t = np.array([-2.0, 0.3 * t_c, 0.7 * t_c, t_c, t_c + 2.0])
                mid = meet + side * perp * 4 + along * float(rng.uniform(-5, 5))
                wps = np.stack([start + side * perp * 2, start, mid, meet, meet - side * perp * 3])
                targets.append(drone(k + 1, CrashPath(SplinePath(wp_t, wps), t_c, ground_z=0.0)))
            meta["crash_time_s"] = t_c
        elif name == "X1":
            targets.append(drone(1, polar_path(rng, centre, dur, yaw0, bhalf, 12, 45, dh_max, vhalf)))
            for k in range(3):
                b = Target(
                    10 + k,
                    TargetModel.random("bird", rng),
                    polar_path(rng, centre, dur, yaw0, bhalf * 1.2, 8, 60, dh_max, vhalf, leg_s=3.0),
                )
                targets.append(b)
            occluders += scatter_trees(rng, home, 30, 80, 250, yaw0, 0.8, (8.0, 18.0))
        else:  # X2
            for k in range(n_drones):
                targets.append(
                    drone(k + 1, polar_path(rng, centre, dur, yaw0, bhalf, dmin, dmax, dh_max, vhalf))
                )
            targets.append(
                Target(
                    10,
                    TargetModel.random("bird", rng),
                    polar_path(rng, centre, dur, yaw0, bhalf, 15, 50, 8, vhalf, leg_s=3.0),
                )
            )
            ga = TargetModel.random("airplane", rng)
            ga.variant, ga.size_m = 0, 11.0
            targets.append(Target(20, ga, _crossing(home, yaw0, 450.0, 55.0, dur, rng, 60.0, hfov)))
            liner = TargetModel.random("airplane", rng)
            liner.variant, liner.size_m = 1, 36.0
            targets.append(Target(21, liner, _crossing(home, yaw0, 5000.0, 230.0, dur, rng, 900.0, hfov)))
    elif name in ("M1", "M2", "M3", "X3"):
        if name == "M3":
            cpts = (
                home
                + np.array(
                    [[0, 0, 0], [15, 10, 0], [30, 5, -3], [45, 20, 0], [60, 10, 0], [75, 25, 0]], float
                )
                @ np.array(euler_to_matrix(0, 0, yaw0)).T
            )
            path = SplinePath.constant_speed(cpts, 75.0 / (dur + 4), t0=-2.0)
            pos = path
        else:
            path = Static(home)
            pos = path
        amp1, amp2 = (0.3, 0.12) if name != "X3" else (0.35, 0.0)
        ph = float(rng.uniform(0, 2 * math.pi))
        for k in range(n_drones):
            targets.append(
                drone(
                    k + 1,
                    polar_path(rng, path, dur, yaw0, 0.9, dmin + 2, dmax, dh_max, vhalf, leg_s=5.0),
                )
            )
        drone_paths = [tg.path for tg in targets]

        def aim(t: float, paths=drone_paths) -> np.ndarray:
            return np.mean([p(t) for p in paths], axis=0)

        def euler(t: float, ph=ph, amp1=amp1, amp2=amp2, aim=aim) -> np.ndarray:
            # The operator pans after the drones with a lag and overshoot, so they drift through the view.
            d = aim(t - 1.2) - pos(t)
            y = math.atan2(d[1], d[0]) + amp1 * math.sin(2 * math.pi * t / 11.0 + ph)
            y += amp2 * math.sin(2 * math.pi * t / 4.3)
            return np.array([0.0, 0.0, y])

        def extra(t: float, ph=ph) -> tuple[float, float]:
            return 0.06 * math.sin(2 * math.pi * t / 9.0 + ph), 0.0

        platform = PlatformMotion(
            position=lambda t, pos=pos: pos(t),
            euler=euler,
            gimbal=_stabilised_gimbal(euler, aim, pos, 0.0, lag=1.2, extra=extra),
            vibration=vib,
        )
        if name == "X3":
            for k in range(2):
                targets.append(
                    Target(
                        10 + k,
                        TargetModel.random("bird", rng),
                        polar_path(rng, path, dur, yaw0, amp1, 10, 45, 6, vhalf, leg_s=3.0),
                    )
                )
            targets.append(
                Target(
                    30,
                    TargetModel.random("helicopter", rng),
                    polar_path(rng, path, dur, yaw0, amp1, 200, 450, 30, vhalf, leg_s=8.0),
                )
            )
        degr = Degradations(noise_sigma=1.5, motion_blur_s=0.004)
        if name == "M3":
            occluders += scatter_buildings(rng, home * np.array([1, 1, 0]), 25, 150, 900)
    elif name in ("T1", "T2", "T3"):
        from sim_fixtures.replay import SITL_LOG_DIR, AttitudeReplay, GimbalReplay

        centre = Static(home)
        if name == "T3":
            log = SITL_LOG_DIR / "b_yaw_sweep.tlog"
            replay = AttitudeReplay(log, 1.0)
            # The log's gimbal as the mount reported it (body-relative, steps included), raised 45 deg
            # so its default -45 deg look is level: the pipeline gets this gimbal in its telemetry.
            mount = GimbalReplay(log, 1.0, pitch_offset=math.radians(45.0))

            def euler(t: float, replay=replay, off=yaw0 - float(replay(0.0)[2])) -> np.ndarray:
                return replay(t) + np.array([0.0, 0.0, off])

            platform = PlatformMotion(position=lambda t: home, euler=euler, gimbal=mount, vibration=vib)
            bearings = np.radians(_T3_BEARINGS_DEG[:n_drones])
        else:
            log, t0 = ("b_yaw_sweep", 3.0) if name == "T1" else ("c_square_land", 8.0)
            replay = AttitudeReplay(SITL_LOG_DIR / f"{log}.tlog", t0)
            # The logged vehicle flies its own heading; turn it so the sweep's middle faces yaw0.
            y_mid = 0.5 * (replay.rpy[:, 2].min() + replay.rpy[:, 2].max())

            def euler(t: float, replay=replay, off=yaw0 - y_mid) -> np.ndarray:
                return replay(t) + np.array([0.0, 0.0, off])

            platform = PlatformMotion(
                position=lambda t: home,
                euler=euler,
                # Pitch held level by the mount (the log's own gimbal looks at the ground).
                gimbal=_stabilised_gimbal(euler, None, lambda t: home, 0.03),
                vibration=vib,
            )
            y_lo, y_hi = replay.rpy[:, 2].min() - y_mid, replay.rpy[:, 2].max() - y_mid
            if name == "T1":  # spread over the swept sector, inside it by half a field of view
                bearings = np.linspace(y_lo + hfov / 2, y_hi - hfov / 2, n_drones)
            else:  # one drone ahead of each leg of the square
                bearings = np.arange(n_drones) * (math.pi / 2) + (replay(1.0)[2] - y_mid)
        for k, b in enumerate(bearings):
            targets.append(
                drone(
                    k + 1,
                    polar_path(
                        rng,
                        centre,
                        dur,
                        yaw0,
                        0.12,
                        dmin,
                        dmax,
                        dh_max,
                        vhalf,
                        leg_s=5.0,
                        bearing_bias=float(b),
                    ),
                )
            )
        degr = Degradations(noise_sigma=1.5, motion_blur_s=0.004)
    else:  # follow scenarios M4..M7
        speed = {"M4": 6.0, "M5": 5.0, "M6": 6.0, "M7": 7.0}[name]
        lead1 = dmin if name != "M7" else 12.0
        lead2 = dmax * 1.8 if name in ("M5", "M6", "M7") else None
        length = speed * (dur + 10) + 60
        pts = _loop_path(rng, home, length, 30.0, 0.35, sharp=(name == "M7"))
        cam_path = SplinePath.constant_speed(pts, speed, t0=-3.0)
        t1 = OffsetAlong(cam_path, lead1 / speed, np.array([0.0, 0.0, -0.5]), wobble=1.0, seed=seed)
        targets.append(drone(1, t1))
        if lead2 is not None:
            targets.append(
                drone(
                    2,
                    OffsetAlong(
                        cam_path, lead2 / speed, np.array([0.0, 0.0, -1.5]), wobble=3.0, seed=seed + 1
                    ),
                )
            )
        yaw_osc = (0.18, 7.0) if name in ("M5", "M6") else (0.0, 1.0)
        euler = _follow_euler(cam_path, t1, 0.3, yaw_osc)
        platform = PlatformMotion(
            position=cam_path,
            euler=euler,
            gimbal=_stabilised_gimbal(euler, t1, cam_path, 0.0, lag=0.3),
            vibration=Vibration.random(rng, 0.002),
        )
        if low:
            c = home * np.array([1, 1, 0])
            # Trees stay below the flight altitude (the platform flies over them, not through them).
            occluders += scatter_trees(rng, c, 260, 20, 400, None, math.pi, (5.0, min(15.0, 0.7 * alt)))
            occluders += scatter_buildings(rng, c, 20, 60, 400, h_max=min(18.0, 0.7 * alt))
        degr = Degradations(noise_sigma=1.5, motion_blur_s=0.004)
    scene = Scene(bg, light, occluders, targets)
    return ScenarioSpec(name, desc, dur, platform, scene, degr, 30.0, meta)


def _crossing(
    home: np.ndarray,
    yaw0: float,
    dist: float,
    speed: float,
    dur: float,
    rng: np.random.Generator,
    height: float,
    hfov: float,
) -> SplinePath:
    """A straight pass across the view at ``dist`` metres, ``height`` above the camera."""
    b0 = yaw0 + float(rng.uniform(-0.15, 0.15))
    c = home + dist * np.array([math.cos(b0), math.sin(b0), 0.0]) + np.array([0.0, 0.0, -height])
    dirv = np.array([-math.sin(b0), math.cos(b0), 0.0]) * (1 if rng.random() < 0.5 else -1)
    half = speed * dur / 2
    pts = np.stack([c - dirv * (half + speed * 5), c, c + dirv * (half + speed * 5)])
    return SplinePath(np.array([-5.0, dur / 2, dur + 5.0]), pts)
