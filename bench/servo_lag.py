"""Experiment: T3's gimbal steps with a servo that takes time to get where it reports.

ArduPilot's servo mount reports the angle it commands, at once, while the servo slews there at its
own rate. ``python -m bench.servo_lag --slew-deg-s 600`` renders T3 with the camera's gimbal
rate-limited to that slew (per axis) while the telemetry reports the commanded, stepped angle, and
prints the ego-motion ablation of it (30 fps, full length; ~4 min here). The simulator's scenario
factory is wrapped for the run only; no shipped option changes.
"""

from __future__ import annotations

import argparse
import dataclasses
from collections.abc import Callable

import numpy as np

from common.argtypes import number


def _slewed(cmd: Callable[[float], np.ndarray], t0: float, t1: float, rate_rad_s: float):
    """``cmd`` (roll, pitch, yaw of the gimbal over time) followed at most ``rate_rad_s`` per axis."""
    dt = 0.001
    t = np.arange(t0, t1, dt)
    g = np.array([cmd(float(x)) for x in t])
    phys = g.copy()
    step = rate_rad_s * dt
    for i in range(1, len(t)):
        phys[i] = phys[i - 1] + np.clip(g[i] - phys[i - 1], -step, step)

    def gimbal(x: float) -> np.ndarray:
        return np.array([np.interp(x, t, phys[:, j]) for j in range(3)])

    return gimbal


def _with_servo_lag(get_scenario, rate_deg_s: float):
    def build(name, *args, **kwargs):
        sc = get_scenario(name, *args, **kwargs)
        if str(name).upper() != "T3":
            return sc
        platform = sc.spec.platform
        reporting = dataclasses.replace(platform)  # keeps the commanded gimbal
        platform.gimbal = _slewed(platform.gimbal, -0.2, sc.duration_s + 0.3, np.radians(rate_deg_s))
        sc._att_cache.clear()  # the rendered attitude now follows the slewed gimbal
        sc.reported_attitude = lambda t: reporting.attitude_at(float(t))
        return sc

    return build


def main(argv: list[str] | None = None) -> int:
    """Run the experiment and print its table."""
    p = argparse.ArgumentParser(prog="python -m bench.servo_lag", description=__doc__.splitlines()[0])
    p.add_argument("--slew-deg-s", type=number(0, 10000, lo_open=True), default=600.0, help="servo slew rate")
    p.add_argument("--seed", type=number(0, integer=True), default=0)
    args = p.parse_args(argv)
    import sim_fixtures.scenario as scenario
    from app.config import load_app_config
    from bench import ablation

    original = scenario.get_scenario
    scenario.get_scenario = _with_servo_lag(original, args.slew_deg_s)
    try:
        _, md = ablation.run(load_app_config(), ["T3"], None, seed=args.seed)
    finally:
        scenario.get_scenario = original
    print(f"T3 with a servo slewing at {args.slew_deg_s:g} deg/s (telemetry: the commanded angle)\n\n{md}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
