"""3-D target and occluder models built from boxes and ellipsoids (sizes in metres).

Each model returns primitives in NED for one instant, so rotors spin and wings flap with time.
Every primitive carries a material: a BGR colour for the visible image and a temperature in
degrees Celsius for the thermal image.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

AIR_TEMP_C = 15.0


@dataclass
class Prim:
    """A box (``kind="box"``) or ellipsoid (``"ell"``) whose half-axes are the columns of ``axes``."""

    kind: str
    center: np.ndarray  # (3,) NED
    axes: np.ndarray  # (3, 3) columns: half-axis vectors in NED
    color: tuple[float, float, float]  # BGR 0..255
    temp: float  # deg C
    obj_id: int = 0
    top_color: tuple[float, float, float] | None = None  # boxes: colour of the face pointing up
    alpha: float = 1.0  # < 1: translucent (spinning-rotor discs)


def _rz(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _rx(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[1.0, 0.0, 0.0], [0.0, c, -s], [0.0, s, c]])


def _ry(a: float) -> np.ndarray:
    c, s = math.cos(a), math.sin(a)
    return np.array([[c, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, c]])


# A local part: kind, centre in the body frame (FRD), local rotation, half extents, colour, temperature.
Part = tuple[str, tuple[float, float, float], np.ndarray, tuple[float, float, float], tuple, float]

_I3 = np.eye(3)

DRONE_COLORS = [(40, 40, 40), (225, 225, 225), (60, 60, 70), (30, 30, 30), (200, 205, 210), (35, 60, 150)]
BIRD_COLORS = [(40, 60, 80), (30, 30, 30), (200, 200, 200), (60, 85, 110), (90, 95, 100)]
PLANE_COLORS = [(235, 235, 235), (220, 222, 225), (200, 200, 205)]
HELI_COLORS = [(30, 30, 200), (40, 40, 40), (230, 230, 230), (40, 110, 40), (20, 140, 230)]


@dataclass
class TargetModel:
    """A flying object: class name, characteristic size (m) and per-instance appearance."""

    class_name: str
    size_m: float
    color: tuple[float, float, float]
    variant: int = 0
    phase: float = 0.0
    rate_hz: float = 0.0  # rotor speed / flapping frequency
    extra: dict = field(default_factory=dict)

    @classmethod
    def random(cls, class_name: str, rng: np.random.Generator, size_m: float | None = None) -> TargetModel:
        """Random instance of a class with a plausible size."""
        if class_name == "drone":
            variant = int(rng.integers(0, 4))  # 0-2 quadcopters, 3 fixed wing
            size = size_m or (float(rng.uniform(1.2, 3.0)) if variant == 3 else float(rng.uniform(0.3, 0.9)))
            color = DRONE_COLORS[int(rng.integers(len(DRONE_COLORS)))]
            rate = float(rng.uniform(6.0, 11.0))
        elif class_name == "bird":
            variant = int(rng.integers(0, 2))
            size = size_m or float(rng.uniform(0.3, 1.6))
            color = BIRD_COLORS[int(rng.integers(len(BIRD_COLORS)))]
            rate = float(rng.uniform(2.0, 6.0)) / max(size, 0.3) ** 0.5
        elif class_name == "airplane":
            variant = int(rng.integers(0, 2))  # 0 light aircraft, 1 airliner
            size = size_m or (float(rng.uniform(28, 60)) if variant else float(rng.uniform(9, 14)))
            color = PLANE_COLORS[int(rng.integers(len(PLANE_COLORS)))]
            rate = 40.0
        elif class_name == "helicopter":
            variant = 0
            size = size_m or float(rng.uniform(9, 15))
            color = HELI_COLORS[int(rng.integers(len(HELI_COLORS)))]
            rate = float(rng.uniform(4.5, 6.0))
        else:
            raise ValueError(f"unknown target class {class_name!r}")
        return cls(class_name, size, color, variant, float(rng.uniform(0, 2 * math.pi)), rate)

    def parts(self, t: float) -> list[Part]:
        """Body-frame parts at time ``t``."""
        if self.class_name == "drone":
            return _fixed_wing(self, t) if self.variant == 3 else _quad(self, t)
        if self.class_name == "bird":
            return _bird(self, t)
        if self.class_name == "airplane":
            return _airplane(self, t)
        return _helicopter(self, t)

    def prims(self, t: float, pos: np.ndarray, R: np.ndarray, obj_id: int) -> list[Prim]:  # noqa: N803
        """Primitives in NED for an object at ``pos`` with attitude ``R`` (R_ned_from_body)."""
        out = []
        for part in self.parts(t):
            kind, c, Rl, half, color, temp = part[:6]
            axes = R @ Rl * np.asarray(half)[None, :]
            alpha = float(part[6]) if len(part) > 6 else 1.0
            out.append(Prim(kind, pos + R @ np.asarray(c), axes, color, temp, obj_id, alpha=alpha))
        return out


def _shade(c: tuple, k: float) -> tuple[float, float, float]:
    return (min(255.0, c[0] * k), min(255.0, c[1] * k), min(255.0, c[2] * k))


def _quad(m: TargetModel, t: float) -> list[Part]:
    s = m.size_m / 0.5  # size is the motor-to-motor diagonal
    arm = m.size_m / 2
    body, dark = m.color, (25, 25, 25)
    parts: list[Part] = [
        ("box", (0, 0, 0), _I3, (0.09 * s, 0.055 * s, 0.035 * s), body, 32.0),
        (
            "box",
            (0.0, 0, -0.045 * s),
            _I3,
            (0.06 * s, 0.035 * s, 0.012 * s),
            _shade(body, 0.8),
            42.0,
        ),  # battery
    ]
    if m.variant == 1:  # landing gear
        for sy in (-1, 1):
            parts.append(
                ("box", (0, sy * 0.06 * s, 0.08 * s), _I3, (0.08 * s, 0.006 * s, 0.006 * s), dark, 20.0)
            )
    ang0 = math.pi / 4 if m.variant != 2 else 0.0
    prop_r = 0.55 * arm * (0.9 if m.variant == 2 else 1.0)
    for i in range(4):
        a = ang0 + i * math.pi / 2
        ca, sa = math.cos(a), math.sin(a)
        parts.append(
            ("box", (ca * arm / 2, sa * arm / 2, 0), _rz(a), (arm / 2, 0.012 * s, 0.01 * s), dark, 25.0)
        )
        mx, my = ca * arm, sa * arm
        parts.append(("ell", (mx, my, -0.01 * s), _I3, (0.022 * s, 0.022 * s, 0.02 * s), (50, 50, 55), 58.0))
        spin = (1 if i % 2 else -1) * 2 * math.pi * m.rate_hz * 1.37 * t + m.phase + i
        parts.append(
            ("box", (mx, my, -0.03 * s), _rz(spin), (prop_r, 0.012 * s, 0.002 * s), (70, 70, 70), 22.0)
        )
        # The blur disc a spinning propeller leaves in a 1/30 s exposure.
        parts.append(("ell", (mx, my, -0.031 * s), _I3, (prop_r, prop_r, 0.002 * s), (95, 95, 95), 20.0, 0.3))
    return parts


def _fixed_wing(m: TargetModel, t: float) -> list[Part]:
    b = m.size_m  # wingspan
    c = m.color
    spin = 2 * math.pi * m.rate_hz * 3 * t + m.phase
    return [
        ("ell", (0, 0, 0), _I3, (0.32 * b, 0.045 * b, 0.05 * b), c, 25.0),
        ("box", (0.03 * b, 0, -0.02 * b), _I3, (0.08 * b, 0.5 * b, 0.008 * b), c, 20.0),
        ("box", (-0.3 * b, 0, -0.01 * b), _I3, (0.04 * b, 0.16 * b, 0.005 * b), c, 20.0),
        ("box", (-0.3 * b, 0, -0.06 * b), _I3, (0.045 * b, 0.005 * b, 0.05 * b), c, 20.0),
        ("ell", (0.33 * b, 0, 0), _I3, (0.03 * b, 0.03 * b, 0.03 * b), (40, 40, 40), 60.0),
        ("box", (0.36 * b, 0, 0), _rx(spin), (0.004 * b, 0.1 * b, 0.01 * b), (60, 60, 60), 25.0),
    ]


def _bird(m: TargetModel, t: float) -> list[Part]:
    b = m.size_m  # wingspan
    c = m.color
    # Flap with pauses (glide) so the silhouette changes like a real bird.
    glide = 0.5 + 0.5 * math.sin(2 * math.pi * 0.15 * t + m.phase)
    flap = (0.15 + 0.75 * glide) * math.sin(2 * math.pi * m.rate_hz * t + m.phase)
    wing_len = 0.23 * b
    parts: list[Part] = [
        ("ell", (0, 0, 0), _I3, (0.16 * b, 0.055 * b, 0.055 * b), c, 30.0),
        ("ell", (0.17 * b, 0, -0.02 * b), _I3, (0.05 * b, 0.035 * b, 0.035 * b), _shade(c, 1.1), 32.0),
        ("box", (-0.2 * b, 0, 0), _I3, (0.07 * b, 0.05 * b, 0.004 * b), _shade(c, 0.9), 20.0),
    ]
    for sy in (-1, 1):
        Rl = _rx(-sy * flap)
        # Inner and outer wing segments; the outer one folds a bit more on the up-stroke.
        inner_c = np.array(
            [0.0, sy * (0.04 * b + wing_len / 2 * math.cos(flap)), -sy * sy * wing_len / 2 * math.sin(flap)]
        )
        parts.append(("box", tuple(inner_c), Rl, (0.08 * b, wing_len / 2, 0.004 * b), c, 24.0))
        tip_ang = flap * 1.4
        root = np.array([0.0, sy * (0.04 * b + wing_len * math.cos(flap)), -wing_len * math.sin(flap)])
        outer_c = root + np.array(
            [-0.02 * b, sy * wing_len / 2 * math.cos(tip_ang), -wing_len / 2 * math.sin(tip_ang)]
        )
        parts.append(
            (
                "box",
                tuple(outer_c),
                _rx(-sy * tip_ang),
                (0.06 * b, wing_len / 2, 0.003 * b),
                _shade(c, 0.85),
                20.0,
            )
        )
    return parts


def _airplane(m: TargetModel, t: float) -> list[Part]:
    b = m.size_m  # wingspan
    L = b * (1.05 if m.variant else 0.75)  # noqa: N806
    c = m.color
    r = 0.055 * L if m.variant else 0.07 * L
    parts: list[Part] = [
        ("ell", (0, 0, 0), _I3, (L / 2, r, r), c, -5.0 if m.variant else 10.0),
        ("box", (0.02 * L, 0, 0.3 * r), _rz(0.0), (0.09 * b, b / 2, 0.01 * b), _shade(c, 0.95), -10.0),
        ("box", (-0.45 * L, 0, -0.2 * r), _I3, (0.05 * b, 0.17 * b, 0.006 * b), c, -10.0),
        ("box", (-0.44 * L, 0, -1.8 * r), _I3, (0.06 * b, 0.006 * b, 0.09 * b), c, -10.0),
    ]
    if m.variant:
        for sy in (-1, 1):
            parts.append(
                (
                    "ell",
                    (0.12 * L, sy * 0.18 * b, 1.3 * r),
                    _I3,
                    (0.06 * L, 0.5 * r, 0.5 * r),
                    (150, 150, 155),
                    160.0,
                )
            )
    else:
        parts.append(("ell", (0.5 * L, 0, 0), _I3, (0.03 * L, 0.6 * r, 0.6 * r), (60, 60, 60), 80.0))
    return parts


def _helicopter(m: TargetModel, t: float) -> list[Part]:
    d = m.size_m  # main-rotor diameter
    c = m.color
    rot = 2 * math.pi * m.rate_hz * t + m.phase
    parts: list[Part] = [
        ("ell", (0.05 * d, 0, 0), _I3, (0.2 * d, 0.1 * d, 0.11 * d), c, 30.0),
        ("box", (-0.35 * d, 0, -0.04 * d), _I3, (0.22 * d, 0.018 * d, 0.022 * d), c, 25.0),
        ("box", (-0.56 * d, 0, -0.1 * d), _I3, (0.03 * d, 0.006 * d, 0.07 * d), c, 25.0),
        ("ell", (-0.02 * d, 0, -0.1 * d), _I3, (0.08 * d, 0.05 * d, 0.04 * d), (60, 60, 60), 95.0),  # engine
        ("box", (0.02 * d, 0, -0.15 * d), _rz(rot), (d / 2, 0.025 * d, 0.003 * d), (50, 50, 50), 15.0),
        (
            "box",
            (0.02 * d, 0, -0.15 * d),
            _rz(rot + math.pi / 2),
            (d / 2, 0.025 * d, 0.003 * d),
            (50, 50, 50),
            15.0,
        ),
        (
            "box",
            (-0.58 * d, 0.02 * d, -0.1 * d),
            _ry(rot * 5),
            (0.08 * d, 0.002 * d, 0.012 * d),
            (50, 50, 50),
            20.0,
        ),
    ]
    for sy in (-1, 1):
        parts.append(
            (
                "box",
                (0.05 * d, sy * 0.08 * d, 0.14 * d),
                _I3,
                (0.18 * d, 0.006 * d, 0.006 * d),
                (40, 40, 40),
                20.0,
            )
        )
    return parts


def tree_prims(base_ned: np.ndarray, height: float, rng: np.random.Generator, obj_id: int) -> list[Prim]:
    """A tree: trunk plus one to three crown ellipsoids (deciduous) or a tall narrow crown (conifer)."""
    n, e = float(base_ned[0]), float(base_ned[1])
    trunk_h = height * rng.uniform(0.2, 0.4)
    green = (float(rng.uniform(20, 50)), float(rng.uniform(70, 110)), float(rng.uniform(30, 60)))
    r = 0.02 * height + 0.05
    out = [
        Prim("box", np.array([n, e, -trunk_h / 2]), np.diag([r, r, trunk_h / 2]), (40, 55, 70), 19.0, obj_id)
    ]
    conifer = rng.random() < 0.4
    if conifer:
        ch = height - trunk_h * 0.5
        out.append(
            Prim(
                "ell",
                np.array([n, e, -(height - ch / 2)]),
                np.diag([0.18 * height, 0.18 * height, ch / 2]),
                _shade(green, 0.7),
                17.0,
                obj_id,
            )
        )
    else:
        for _ in range(int(rng.integers(1, 4))):
            rad = height * rng.uniform(0.22, 0.35)
            off = rng.normal(0, rad * 0.3, 2)
            cz = -(height - rad * rng.uniform(0.8, 1.2))
            out.append(
                Prim(
                    "ell",
                    np.array([n + off[0], e + off[1], cz]),
                    np.diag([rad, rad, rad * 0.9]),
                    green,
                    float(rng.uniform(16, 19)),
                    obj_id,
                )
            )
    return out


def building_prims(
    base_ned: np.ndarray, size: tuple[float, float, float], yaw: float, rng: np.random.Generator, obj_id: int
) -> list[Prim]:
    """A box building with a differently coloured (and sun-heated) roof."""
    w, d, h = size
    wall = (float(rng.uniform(120, 200)),) * 3
    wall = (wall[0] * 0.95, wall[1], wall[2] * 1.05)
    roof = [(60, 60, 150), (70, 70, 70), (90, 100, 110)][int(rng.integers(3))]
    axes = _rz(yaw) @ np.diag([w / 2, d / 2, h / 2])
    return [
        Prim("box", np.array([base_ned[0], base_ned[1], -h / 2]), axes, wall, 28.0, obj_id, top_color=roof)
    ]
