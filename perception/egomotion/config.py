"""Configuration of the ego-motion stage."""

from __future__ import annotations

import math
from typing import Literal

from pydantic import Field

from common.config_loading import StrictModel


class EgoMotionConfig(StrictModel):
    """How the frame-to-frame homography is estimated.

    ``mode`` selects the cues (for the ablation): ``none`` always reports identity, ``imu`` uses only
    the attitude rotation H = K R K^-1, ``flow`` only optical flow + RANSAC, ``imu+flow`` seeds the
    flow with the IMU rotation and gates it against the IMU prediction.
    """

    mode: Literal["none", "flow", "imu", "imu+flow"] = Field(
        "imu+flow",
        description="cues for the camera motion: 'none' (identity), 'imu' (attitude only), 'flow' (optical "
        "flow only) or 'imu+flow' (flow seeded and checked by the attitude)",
    )
    flow_scale: float = Field(0.5, gt=0.05, le=1.0, description="image scale the flow runs at")
    flow_max_width_px: int = Field(
        320, ge=32, description="cap on the flow image width, so large frames stay within budget"
    )
    dis_preset: Literal["ultrafast", "fast", "medium"] = Field(
        "ultrafast", description="OpenCV DIS optical-flow preset: faster ones are coarser"
    )
    grid_step_px: int = Field(8, ge=2, description="flow sample spacing, in pixels of the scaled image")
    min_gradient: float = Field(
        2.0, ge=0.0, description="mean |gradient| (grey levels/px) a grid cell needs to be sampled"
    )
    ransac_reproj_px: float = Field(2.0, gt=0.0, description="RANSAC inlier threshold, full-res px")
    ransac_max_iters: int = Field(500, ge=10, description="most RANSAC iterations per flow fit")
    min_inliers: int = Field(24, ge=4, description="flow fits with fewer inlier points are not trusted")
    min_inlier_ratio: float = Field(
        0.35,
        ge=0.0,
        le=1.0,
        description="flow fits with a smaller share of inlier points (0-1) are not trusted",
    )
    gate_px: float = Field(
        10.0, gt=0.0, description="max image-corner disagreement (full-res px) between flow and IMU"
    )
    max_rotation_rate_rad_s: float = Field(
        8.0, gt=0.0, description="vehicle attitude deltas implying a faster rotation are treated as absurd"
    )
    max_rotation_per_frame_rad: float = Field(
        0.5, gt=0.0, description="the vehicle's largest rotation between two frames (beyond: absurd)"
    )
    max_gimbal_step_rad: float = Field(
        math.pi,
        gt=0.0,
        le=math.pi,
        description="the camera's largest rotation between two frames a gimbal report may claim: a "
        "servo mount reports its commanded angle, so a gimbal command is a step (refuted by flow "
        "when the frames show none)",
    )
    # A servo mount reports the angle it commands at once and then slews there. Flow that finds the two
    # frames of a reported step continuous is then a camera still on its way, not a step that never
    # happened: the rest of the step is held as a lag between the reported and the actual camera, and
    # flow (seeded with the catch-up at the rate it last measured) follows it down. Where flow stops
    # seeing the motion (sky, a slew too fast for it), the rest is taken at once, as a step. A lag
    # that has not shrunk for gimbal_settle_s is what the frames say the report is off by, and stays
    # as that offset (a report of a step that never came). 0 = a step flow refutes is dropped.
    gimbal_settle_s: float = Field(
        0.3,
        ge=0.0,
        description="a servo lag that has not shrunk for this long is taken as the report's offset",
    )
    max_frame_dt_s: float = Field(1.0, gt=0.0, description="larger frame gaps invalidate the IMU delta")
    exclude_margin_px: float = Field(8.0, ge=0.0, description="dilation of excluded boxes, full-res px")
    seed_with_imu: bool = Field(
        True, description="imu+flow: pre-warp the flow by the attitude rotation, so flow fits only the rest"
    )
    seeded_residual_model: Literal["similarity", "affine", "homography"] = Field(
        "similarity",
        description="model of the flow residual after the IMU pre-warp; few DOF extrapolate safely "
        "from the small textured regions of sky-heavy frames",
    )
    flow_model: Literal["auto", "homography", "affine", "similarity"] = Field(
        "auto",
        description="model fitted by flow alone (no IMU seed); auto = homography when inliers lie in "
        "at least min_homography_support of a 4x4 grid of image cells, else similarity",
    )
    min_homography_support: float = Field(
        0.75,
        ge=0.0,
        le=1.0,
        description="flow_model auto: share (0-1) of the 4x4 image cells holding inliers a homography needs",
    )
