"""Configuration of the target-geometry stage (bearing, range from size priors, geolocation)."""

from __future__ import annotations

from typing import Literal

from pydantic import Field

from common.config_loading import StrictModel


class SizePrior(StrictModel):
    """Characteristic size (largest extent, m) of a class with its relative 1-sigma spread."""

    size_m: float = Field(gt=0.0, description="median largest visible extent of the class, m")
    sigma_rel: float = Field(gt=0.0, description="1-sigma spread of the size, relative (log-normal)")


def _default_priors() -> dict[str, SizePrior]:
    # The largest visible extent, as the detector's box measures it: a small quadcopter's rotors
    # reach past its motor-to-motor diagonal (a 0.35 m diagonal spans about 0.6 m tip to tip), and
    # drones range from palm-sized to over a metre. Airplanes come in two kinds that a box cannot
    # tell apart: light aircraft of 8-16 m span and airliners of 28-80 m. A narrow prior at the
    # airliners leaves a light aircraft three times too far with a confident sigma; the spread is
    # that of the whole class (both kinds within +-2 sigma), which also says, truthfully, that an
    # airplane's range from its box alone is too loose to send as a traffic report.
    return {
        "drone": SizePrior(size_m=0.6, sigma_rel=0.5),
        "bird": SizePrior(size_m=0.5, sigma_rel=0.5),
        "helicopter": SizePrior(size_m=12.0, sigma_rel=0.35),
        "airplane": SizePrior(size_m=35.0, sigma_rel=0.7),
    }


class SizeFilterConfig(StrictModel):
    """Per-track filter of the box's log angular size (``perception/geometry/size_filter.py``)."""

    enabled: bool = Field(
        False,
        description="range from the track's filtered angular size instead of this frame's box alone",
    )
    box_sigma_rel: float = Field(
        0.12,
        ge=0.0,
        description="relative 1-sigma error of one box's extent beyond the pixel term (margins, pose, "
        "blur), the filter's measurement noise with geometry.box_sigma_px",
    )
    rate_noise: float = Field(
        0.3,
        gt=0.0,
        description="how fast the log angular size's rate may change, 1/s per sqrt(s) (white noise on "
        "the rate): larger follows range changes faster and smooths less",
    )
    initial_rate_sigma: float = Field(
        0.5, gt=0.0, description="1-sigma of the log angular size's rate of a new track, 1/s"
    )
    restart_sigma: float = Field(
        4.0,
        gt=0.0,
        description="a box further than this many sigma from the prediction restarts the filter there "
        "(another target under the same ID, or a sudden change of aspect)",
    )
    max_gap_s: float = Field(
        2.0, gt=0.0, description="a track unseen for longer than this restarts its filter, s"
    )


class GeometryConfig(StrictModel):
    """How bearings, ranges and geolocations are derived from a track box."""

    size_priors: dict[str, SizePrior] = Field(
        default_factory=_default_priors, description="size prior per class label, for range from box size"
    )
    unknown_prior: str = Field("drone", description="prior used for 'unknown' or unlisted labels")
    unknown_sigma_rel: float = Field(1.0, gt=0.0, description="relative sigma for the unknown prior")
    range_model: Literal["mixture", "top_label"] = Field(
        "mixture",
        description="mixture: range of the most probable class, spread over every class the scores "
        "allow (perception/geometry/range_mixture.py); top_label: the label's prior alone",
    )
    unlocked_prior_weight: float = Field(
        0.1,
        ge=0.0,
        le=1.0,
        description="share of the uniform class prior mixed into the class scores of a track whose "
        "class is not locked (mixture)",
    )
    size_measure: Literal["max", "mean", "width", "diagonal"] = Field(
        "max",
        description="which angular extent of the box is matched to the prior size: the longer side, "
        "the mean of both, the width, or the diagonal (the priors must describe the same extent)",
    )
    box_sigma_px: float = Field(1.0, ge=0.0, description="1-sigma error of the box extent, px")
    size_filter: SizeFilterConfig = Field(
        default_factory=SizeFilterConfig,
        description="per-track filtering of the angular size the range is computed from",
    )
    min_angular_size_rad: float = Field(1e-5, gt=0.0, description="below this no range is given")
    bearing_sigma_rad: float = Field(0.01, ge=0.0, description="attitude/calibration error for geo sigma")
    geolocate: bool = Field(
        True, description="give each track a latitude/longitude/altitude from the vehicle's pose and range"
    )
