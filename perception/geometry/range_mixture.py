"""Range from the class probabilities: a mixture over the classes' size priors, in log range.

A box's angular size fixes range only up to the target's metric size, which the class decides, and
the classes differ by two orders of magnitude (a drone of 0.35 m, an airliner of 35 m). The range
reported is that of the most probable class (unbiased when the class is right); its spread is the
mixture's about that point, so a track whose class is uncertain gets a range as wide as the sizes it
could have. A class the classifier locked counts as certain; a track not yet locked mixes a share of
the uniform prior into its class scores, so it stays wide until its class is settled.

All spreads are in log range (relative), as size and range errors multiply: ``sigma_m`` is
``range_m`` times that relative spread, and the true range lies within ``range_m * exp(+-2 s)``
with ``s = sigma_m / range_m`` about 95 % of the time when the priors hold.
"""

from __future__ import annotations

import math
from collections.abc import Mapping

from perception.geometry.config import GeometryConfig
from perception.types import UNKNOWN_LABEL, RangeEstimate


def class_weights(
    label: str, scores: Mapping[str, float], locked: bool, cfg: GeometryConfig
) -> dict[str, float]:
    """Probability of each prior class for a track (sums to 1 over ``cfg.size_priors``)."""
    classes = list(cfg.size_priors)
    uniform = {c: 1.0 / len(classes) for c in classes}
    if locked and label in cfg.size_priors:
        return {c: float(c == label) for c in classes}
    known = {c: max(float(scores.get(c, 0.0)), 0.0) for c in classes} if scores else {}
    total = sum(known.values())
    if total <= 0.0:
        if label not in cfg.size_priors:  # "unknown", or never classified
            return uniform
        known, total = {c: float(c == label) for c in classes}, 1.0
    u = cfg.unlocked_prior_weight
    return {c: (1.0 - u) * known[c] / total + u * uniform[c] for c in classes}


def mixture_range(
    weights: Mapping[str, float], theta: float, theta_sigma_rel: float, cfg: GeometryConfig, point: str
) -> RangeEstimate:
    """Range of class ``point`` for angular size ``theta`` (rad), with the mixture's spread about it.

    ``theta_sigma_rel``: relative 1-sigma error of the measured angular size.
    """
    half = 2.0 * math.tan(theta / 2.0)
    mu0 = math.log(cfg.size_priors[point].size_m / half)
    var = 0.0
    for c, w in weights.items():
        if w <= 0.0:
            continue
        p = cfg.size_priors[c]
        mu = math.log(p.size_m / half)
        var += w * (p.sigma_rel**2 + (mu - mu0) ** 2)
    s = math.sqrt(var + theta_sigma_rel**2)
    rng = math.exp(mu0)
    return RangeEstimate(range_m=rng, sigma_m=rng * s, prior_class=point)


def track_range(
    label: str,
    scores: Mapping[str, float],
    locked: bool,
    theta: float,
    theta_sigma_rel: float,
    cfg: GeometryConfig,
) -> RangeEstimate:
    """:func:`mixture_range` of a track's class weights, about its most probable class (the
    ``cfg.unknown_prior`` class when it has no class), reported as ``unknown`` in that case."""
    w = class_weights(label, scores, locked, cfg)
    if label in cfg.size_priors and (locked or not scores):
        point = label
    elif scores and label != UNKNOWN_LABEL and any(scores.get(c, 0.0) > 0 for c in cfg.size_priors):
        point = max(cfg.size_priors, key=lambda c: scores.get(c, 0.0))
    else:
        point = cfg.unknown_prior
    est = mixture_range(w, theta, theta_sigma_rel, cfg, point)
    if label not in cfg.size_priors:
        est = RangeEstimate(est.range_m, est.sigma_m, UNKNOWN_LABEL)
    return est


def range_too_uncertain(range_m: float | None, sigma_m: float | None, max_sigma_rel: float) -> bool:
    """Whether a range is too wide to act on: relative 1-sigma above ``max_sigma_rel`` (or no range)."""
    if range_m is None or sigma_m is None or not (range_m > 0.0) or not math.isfinite(sigma_m):
        return True
    return sigma_m / range_m > max_sigma_rel
