"""The simulator's own size priors: the visible extent of its targets, per class, as ranging needs it.

Range from a box is ``size / angular size``; the size a class's prior must describe is the longest side
of the box its silhouette fills, seen the way the cameras see it. The simulator declares its targets
(``shapes.TargetModel``: a size distribution and a 3-D shape per class) and flies them on the suite's
paths, so the prior of its world can be computed rather than guessed: every target of every suite
scenario is sampled along its path, its primitives (rotor discs, wings at their flap angle, ...)
projected orthographically onto the plane across the line of sight from the camera, and the longest
side of their union taken. The log of that extent is fitted by its mean and spread: the prior's
``size_m`` is its geometric mean, ``sigma_rel`` its standard deviation in log (range errors
multiply, ``perception/geometry/range_mixture.py``).

The scenarios are built from their own seeds (``DERIVATION_SEEDS``), not from the seeds the suite is
scored or tuned on; only the specification is built, nothing is rendered.

    python -m sim_fixtures.size_priors            # prints the YAML of configs/profiles/sim.yaml
"""

from __future__ import annotations

import argparse
import math
from collections import defaultdict
from dataclasses import dataclass

import numpy as np

from perception.geometry.target import size_extent

# Seeds only this derivation uses: no benchmark scores them, so the priors never see a scored draw.
DERIVATION_SEEDS = tuple(range(500, 520))
SAMPLE_EVERY_S = 0.5


@dataclass(frozen=True)
class ExtentPrior:
    """A class's visible extent: geometric mean (m), log standard deviation, quantiles, sample count."""

    size_m: float
    sigma_rel: float
    p05_m: float
    p95_m: float
    samples: int


def silhouette_extent(prims, view_dir: np.ndarray, up_hint: np.ndarray) -> tuple[float, float]:
    """Width and height (m) of the orthographic box of ``prims`` seen along ``view_dir``.

    Width runs along the part of ``up_hint x view_dir`` across the view (the camera's right), height
    across both. A box's half-extent along a unit ``u`` is ``sum |a_i . u|`` over its half-axes, an
    ellipsoid's ``sqrt(sum (a_i . u)^2)``.
    """
    d = view_dir / np.linalg.norm(view_dir)
    right = np.cross(up_hint, d)
    if np.linalg.norm(right) < 1e-9:
        right = np.cross(np.array([1.0, 0.0, 0.0]), d)
    right /= np.linalg.norm(right)
    down = np.cross(d, right)
    out = []
    for u in (right, down):
        lo, hi = math.inf, -math.inf
        for p in prims:
            proj = p.axes.T @ u
            half = float(np.abs(proj).sum()) if p.kind == "box" else float(np.sqrt((proj**2).sum()))
            c = float(p.center @ u)
            lo, hi = min(lo, c - half), max(hi, c + half)
        out.append(hi - lo)
    return out[0], out[1]


def extent_samples(
    seeds: tuple[int, ...] = DERIVATION_SEEDS,
    scenarios: list[str] | None = None,
    every_s: float = SAMPLE_EVERY_S,
) -> dict[str, list[tuple[float, float]]]:
    """Visible ``(width, height)`` (m) of every target in view, per class, over the suite's scenarios."""
    from sim_fixtures.scenario import SUITE_DEFAULT, get_scenario

    out: dict[str, list[tuple[float, float]]] = defaultdict(list)
    for seed in seeds:
        for name in scenarios or SUITE_DEFAULT:
            sc = get_scenario(name, seed=seed)
            half_fov = sc.hfov / 2
            for t in np.arange(0.0, sc.duration_s, every_s):
                cam = sc.camera_at(float(t))
                fwd, cam_down = cam.R_ned_from_cam[:, 2], cam.R_ned_from_cam[:, 1]
                for tg in sc.spec.scene.targets:
                    if not (tg.active_from <= t <= tg.active_to):
                        continue
                    pos, rot = tg.pose(float(t))
                    los = pos - cam.C
                    dist = float(np.linalg.norm(los))
                    # In view (within the horizontal half field of view of the optical axis) only.
                    if dist < 1.0 or float(los @ fwd) < dist * math.cos(half_fov):
                        continue
                    prims = tg.model.prims(float(t), pos, rot, tg.track_id)
                    w, h = silhouette_extent(prims, los, -cam_down)
                    out[tg.model.class_name].append((w, h))
    return dict(out)


def fit_priors(
    samples: dict[str, list[tuple[float, float]]], size_measure: str = "max"
) -> dict[str, ExtentPrior]:
    """Log-normal fit of each class's extents, measured as ``size_measure``."""
    fits = {}
    for cls, wh in sorted(samples.items()):
        vals = [size_extent(w, h, size_measure) for w, h in wh]
        logs = np.log(np.asarray(vals, float))
        fits[cls] = ExtentPrior(
            size_m=float(np.exp(logs.mean())),
            sigma_rel=float(logs.std()),
            p05_m=float(np.exp(np.percentile(logs, 5))),
            p95_m=float(np.exp(np.percentile(logs, 95))),
            samples=len(vals),
        )
    return fits


def derive(
    seeds: tuple[int, ...] = DERIVATION_SEEDS, every_s: float = SAMPLE_EVERY_S, size_measure: str = "max"
) -> dict[str, ExtentPrior]:
    """The simulator's size prior per class for ``size_measure``."""
    return fit_priors(extent_samples(seeds, every_s=every_s), size_measure)


def as_yaml(fits: dict[str, ExtentPrior], size_measure: str = "max") -> str:
    """The ``geometry`` block of the sim profile (2 decimals)."""
    lines = ["geometry:", f"  size_measure: {size_measure}", "  size_priors:"]
    for cls, f in fits.items():
        lines.append(f"    {cls}: {{size_m: {f.size_m:.2f}, sigma_rel: {f.sigma_rel:.2f}}}")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=len(DERIVATION_SEEDS), help="how many derivation seeds")
    ap.add_argument("--size-measure", default="max", choices=["max", "mean", "width", "diagonal"])
    args = ap.parse_args(argv)
    fits = derive(DERIVATION_SEEDS[: args.seeds], size_measure=args.size_measure)
    for cls, f in fits.items():
        print(
            f"# {cls}: {f.samples} samples, 5-95 % {f.p05_m:.2f}-{f.p95_m:.2f} m, "
            f"geometric mean {f.size_m:.3f} m, log sd {f.sigma_rel:.3f}"
        )
    print(as_yaml(fits, args.size_measure))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
