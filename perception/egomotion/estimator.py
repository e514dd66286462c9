"""Frame-to-frame homography from the attitude rotation (H = K R K^-1) refined by optical flow.

Per frame: the IMU cue is the rotation between the two frames' camera attitudes (vehicle +
gimbal); it is rejected when missing, non-finite, going backwards in time or implying an absurd
rotation of the vehicle. The gimbal may step: a servo mount reports its commanded angle, so every
gimbal command arrives as a jump of the view between two frames, which flow cannot follow (the
views rarely overlap) but can refute: unseeded flow that finds the two frames continuous, with a
healthy fit of its own, says the camera has not got there (yet). The rest of the step is then held
as a lag between the reported and the actual camera, which flow follows down while the servo slews
(``gimbal_settle_s``); where flow loses the motion the rest is taken at once, and a lag that stops
shrinking is the report's offset.

The flow cue is DIS optical flow on a downscaled grey image, sampled on a grid of textured cells
away from excluded boxes, with a RANSAC fit. When the IMU cue is there the previous
image is pre-warped by it, flow only finds the residual (fitted as a similarity), and the result is
accepted ("imu+flow") only if it moves the image corners less than ``gate_px`` away from the IMU
prediction; otherwise flow locked onto a moving target and the IMU homography is used ("imu").
Without IMU the flow homography is used alone ("flow"); with neither, identity.

Pixel coordinates follow the project convention (origin at the top-left *corner* of the top-left
pixel); OpenCV's images index pixel centres, so conversions go through :func:`_to_index`.
"""

from __future__ import annotations

import logging
import math
from collections.abc import Sequence
from dataclasses import dataclass

import cv2
import numpy as np

from perception.egomotion.config import EgoMotionConfig
from perception.geometry.rotations import (
    camera_rotation,
    euler_to_matrix,
    rotation_from_homography,
    rotation_homography,
)
from perception.types import Attitude, CameraIntrinsics, Frame, Homography

log = logging.getLogger(__name__)

_PRESETS = {
    "ultrafast": cv2.DISOPTICAL_FLOW_PRESET_ULTRAFAST,
    "fast": cv2.DISOPTICAL_FLOW_PRESET_FAST,
    "medium": cv2.DISOPTICAL_FLOW_PRESET_MEDIUM,
}


def _to_index(scale: float) -> np.ndarray:
    """Map project (corner-origin, full-res) coordinates to OpenCV index coordinates of a scaled image."""
    return np.array([[scale, 0.0, 0.5 * scale - 0.5], [0.0, scale, 0.5 * scale - 0.5], [0.0, 0.0, 1.0]])


def corner_disagreement(H1: np.ndarray, H2: np.ndarray, width: int, height: int) -> float:  # noqa: N803
    """Largest distance (px) between where two homographies send the image corners."""
    c = np.array([[0, 0, 1], [width, 0, 1], [0, height, 1], [width, height, 1]], dtype=float).T
    a, b = H1 @ c, H2 @ c
    with np.errstate(divide="ignore", invalid="ignore"):
        d = np.linalg.norm(a[:2] / a[2] - b[:2] / b[2], axis=0)
    return float(np.max(d)) if np.all(np.isfinite(d)) else math.inf


def _warp_boxes(H: np.ndarray, boxes: np.ndarray) -> np.ndarray:  # noqa: N803
    """Axis-aligned bounds of xyxy boxes after a homography."""
    x1, y1, x2, y2 = boxes.T
    pts = np.stack([np.stack([x1, y1]), np.stack([x2, y1]), np.stack([x1, y2]), np.stack([x2, y2])])
    hom = np.concatenate([pts, np.ones((4, 1, len(boxes)))], axis=1)  # (4 corners, 3, N)
    m = np.einsum("ij,cjn->cin", H, hom)
    xy = m[:, :2] / m[:, 2:3]
    return np.stack([xy[:, 0].min(0), xy[:, 1].min(0), xy[:, 0].max(0), xy[:, 1].max(0)], axis=1)


def _sane(H: np.ndarray | None) -> bool:  # noqa: N803
    """Finite, orientation-preserving, not wildly scaling: what a frame-to-frame map can be."""
    if H is None or not np.all(np.isfinite(H)) or abs(H[2, 2]) < 1e-12:
        return False
    Hn = H / H[2, 2]  # noqa: N806
    det = float(np.linalg.det(Hn[:2, :2]))
    return 0.25 < det < 4.0 and float(np.abs(Hn[2, :2]).max()) < 0.01


def _angle(Ra: np.ndarray, Rb: np.ndarray) -> float:  # noqa: N803
    """Angle (rad) of the rotation between two rotation matrices."""
    return math.acos(max(-1.0, min(1.0, (float(np.trace(Ra.T @ Rb)) - 1.0) / 2.0)))


def _toward_identity(L: np.ndarray, angle: float) -> np.ndarray:  # noqa: N803
    """``L`` turned ``angle`` (rad) back towards the identity about its own axis (identity if past it)."""
    rvec, _ = cv2.Rodrigues(L)
    theta = float(np.linalg.norm(rvec))
    if theta <= angle or theta < 1e-12:
        return np.eye(3)
    R, _ = cv2.Rodrigues(rvec * ((theta - angle) / theta))  # noqa: N806
    return R


def _body_R(att: Attitude) -> np.ndarray | None:  # noqa: N802
    """The vehicle's R_ned_from_body, or None where the camera does not turn with it (an
    earth-frame gimbal) or the sample is broken."""
    if att.gimbal_q is not None and att.gimbal_frame == "earth":
        return None
    R = euler_to_matrix(att.roll, att.pitch, att.yaw)  # noqa: N806
    return R if np.all(np.isfinite(R)) else None


@dataclass
class FlowResult:
    """The flow cue of one frame: homography (full-res, prev -> cur) and its RANSAC support."""

    matrix: np.ndarray | None
    inlier_ratio: float
    num_samples: int
    num_inliers: int


class EgoMotionEstimator:
    """Estimates the homography mapping previous-frame pixels to current-frame pixels.

    Call :meth:`update` once per frame, in order. The last decision is kept in ``last_*`` fields
    for logging (``last_disagreement_px``, ``last_imu_reason``, ``last_flow``); ``size_changed``
    is True after an update that reset the estimator because the frame size changed.
    """

    def __init__(self, cfg: EgoMotionConfig | None = None) -> None:
        self.cfg = cfg or EgoMotionConfig()
        self._dis = cv2.DISOpticalFlow_create(_PRESETS[self.cfg.dis_preset])
        self.reset()

    def reset(self) -> None:
        """Forget the previous frame (next update returns identity)."""
        self._prev_small: np.ndarray | None = None
        self._prev_shape: tuple[int, int] | None = None
        # The previous frame's camera rotation: the reported one, times the servo lag while one is held.
        self._prev_R: np.ndarray | None = None
        self._lag: np.ndarray | None = None  # R_reported^T R_actual of the previous frame, or None
        self._lag_rate = 0.0  # rad per frame the camera last caught up by
        self._lag_since: float = math.nan  # frame time the camera last caught up by something
        self._prev_Rb: np.ndarray | None = None
        self.last_step_deg: float = math.nan
        self._prev_att_t: float | None = None
        self._prev_frame_t: float | None = None
        self.last_disagreement_px: float = math.nan
        self.last_imu_reason: str = ""
        self.last_flow: FlowResult | None = None
        self.size_changed = False

    # -- IMU cue -------------------------------------------------------------------------------
    def _camera_R(self, att: Attitude | None) -> tuple[np.ndarray | None, str]:  # noqa: N802
        if att is None:
            return None, "no attitude"
        if not att.is_finite():
            return None, "non-finite attitude"
        try:
            R = camera_rotation(att)  # noqa: N806
        except ValueError as exc:
            return None, f"bad attitude: {exc}"
        if not np.all(np.isfinite(R)):
            return None, "non-finite rotation"
        return R, ""

    def _imu_homography(
        self,
        K: np.ndarray,
        R: np.ndarray | None,
        Rb: np.ndarray | None,
        att: Attitude | None,
        frame_t: float,  # noqa: N803
    ) -> tuple[np.ndarray | None, str]:
        """The rotation homography from the previous frame (or None and why not); ``Rb`` is the
        vehicle's own rotation (``_body_R``), bounded separately from the camera's."""
        if R is None or att is None:
            return None, "no attitude"
        if self._prev_R is None:
            return None, "no previous attitude"
        if self._prev_att_t is not None and att.timestamp < self._prev_att_t:
            return None, "attitude time went backwards"
        dt = frame_t - self._prev_frame_t if self._prev_frame_t is not None else math.nan
        if not math.isfinite(dt) or dt < 0:
            return None, "frame time went backwards"
        if dt > self.cfg.max_frame_dt_s:
            return None, f"frame gap {dt:.2f}s too long"
        cfg = self.cfg
        angle = _angle(self._prev_R, R)
        # The vehicle's own rotation is bounded by physics; the camera's may step with the gimbal.
        body = angle
        if att.gimbal_q is not None:
            body = _angle(self._prev_Rb, Rb) if Rb is not None and self._prev_Rb is not None else 0.0
        if body > cfg.max_rotation_per_frame_rad or (dt > 0 and body / dt > cfg.max_rotation_rate_rad_s):
            return None, f"absurd rotation {math.degrees(body):.1f} deg in {dt:.3f}s"
        if angle > cfg.max_gimbal_step_rad:
            return None, f"absurd gimbal step {math.degrees(angle):.1f} deg"
        step = angle > cfg.max_rotation_per_frame_rad or (dt > 0 and angle / dt > cfg.max_rotation_rate_rad_s)
        H = rotation_homography(K, self._prev_R, R)  # noqa: N806
        # A step's homography maps far off the image (or behind the camera): finite is all it can be.
        if not (_sane(H) or (step and np.all(np.isfinite(H)))):
            return None, "degenerate IMU homography"
        self.last_step_deg = math.degrees(angle) if step else math.nan
        return H, ""

    # -- Flow cue ------------------------------------------------------------------------------
    def _flow_homography(
        self,
        cur_small: np.ndarray,
        seed: np.ndarray | None,
        exclude_boxes: Sequence[np.ndarray] | None,
        width: int,
        height: int,
    ) -> FlowResult:
        cfg = self.cfg
        s = cur_small.shape[1] / width
        T = _to_index(s)  # noqa: N806
        prev = self._prev_small
        assert prev is not None
        h_s, w_s = cur_small.shape
        step = cfg.grid_step_px
        gy, gx = np.mgrid[step // 2 : h_s : step, step // 2 : w_s : step]
        valid = np.ones(gx.shape, dtype=bool)
        if seed is not None:
            # Pre-warp the previous frame by the IMU rotation so flow only finds the residual.
            Hs = T @ seed @ np.linalg.inv(T)  # noqa: N806
            prev = cv2.warpPerspective(
                prev, Hs, (w_s, h_s), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
            )
            # Samples whose source lies outside the previous image carry no information.
            pts = np.stack([gx.ravel(), gy.ravel(), np.ones(gx.size)]).astype(float)
            src = np.linalg.inv(Hs) @ pts
            sx, sy = src[0] / src[2], src[1] / src[2]
            m = step / 2.0
            inside = (sx >= m) & (sx <= w_s - 1 - m) & (sy >= m) & (sy <= h_s - 1 - m)
            valid &= inside.reshape(gx.shape)
        # Textureless cells (sky) give meaningless flow.
        gxx = cv2.Sobel(cur_small, cv2.CV_16S, 1, 0, ksize=3)
        gyy = cv2.Sobel(cur_small, cv2.CV_16S, 0, 1, ksize=3)
        grad = cv2.add(cv2.convertScaleAbs(gxx, alpha=0.125), cv2.convertScaleAbs(gyy, alpha=0.125))
        r = step // 2
        integ = cv2.integral(grad)
        y0, y1 = np.clip(gy - r, 0, h_s), np.clip(gy + r, 0, h_s)
        x0, x1 = np.clip(gx - r, 0, w_s), np.clip(gx + r, 0, w_s)
        area = np.maximum((y1 - y0) * (x1 - x0), 1)
        mean_grad = (integ[y1, x1] - integ[y0, x1] - integ[y1, x0] + integ[y0, x0]) / area
        valid &= mean_grad >= cfg.min_gradient
        if exclude_boxes is not None and len(exclude_boxes):
            boxes = np.asarray(exclude_boxes, dtype=float).reshape(-1, 4)
            boxes = boxes[np.all(np.isfinite(boxes), axis=1)]
            if seed is not None and len(boxes):
                # Boxes may come from the previous frame: also exclude where the rotation moves them.
                boxes = np.concatenate([boxes, _warp_boxes(seed, boxes)])
            mg = cfg.exclude_margin_px
            # Grid positions back in full-res project coordinates; a column / row is covered by
            # a box when it lies within its (dilated) x / y range: (boxes, grid) broadcasts.
            fx = (gx[0] + 0.5) / s
            fy = (gy[:, 0] + 0.5) / s
            in_x = (fx[None, :] >= boxes[:, 0:1] - mg) & (fx[None, :] <= boxes[:, 2:3] + mg)
            in_y = (fy[None, :] >= boxes[:, 1:2] - mg) & (fy[None, :] <= boxes[:, 3:4] + mg)
            covered = (in_y.astype(np.int32).T @ in_x.astype(np.int32)) > 0  # (rows, cols)
            valid &= ~covered
        n = int(valid.sum())
        if n < max(cfg.min_inliers, 4):
            return FlowResult(None, 0.0, n, 0)
        try:
            flow = self._dis.calc(prev, cur_small, None)
        except cv2.error:
            # DIS sizes its pyramid from the width, and a very thin frame (e.g. 640x8) leaves
            # a coarsest level of zero rows: no flow cue here, the IMU cue or identity decides.
            return FlowResult(None, 0.0, n, 0)
        qx, qy = gx[valid].astype(float), gy[valid].astype(float)
        f = flow[gy[valid], gx[valid]]
        # Corner-origin full-res coordinates: x_full = (x_idx + 0.5) / s.
        src = np.stack([(qx + 0.5) / s, (qy + 0.5) / s], axis=1)
        dst = np.stack([(qx + f[:, 0] + 0.5) / s, (qy + f[:, 1] + 0.5) / s], axis=1)
        if not np.all(np.isfinite(dst)):
            keep = np.all(np.isfinite(dst), axis=1)
            src, dst = src[keep], dst[keep]
            if len(src) < max(cfg.min_inliers, 4):
                return FlowResult(None, 0.0, n, 0)
        model = cfg.seeded_residual_model if seed is not None else cfg.flow_model
        H, mask = self._fit(src, dst, "homography" if model == "auto" else model)  # noqa: N806
        if model == "auto" and H is not None and mask is not None:
            inl = src[mask.ravel().astype(bool)]
            # Share of a 4 x 4 grid of image cells holding inliers.
            cells = np.unique(np.minimum((inl[:, 1] * 4 // height) * 4 + inl[:, 0] * 4 // width, 15))
            if len(cells) / 16.0 < cfg.min_homography_support:
                # Support confined to a small patch (sky-heavy frame): perspective terms would
                # extrapolate wildly, a similarity does not.
                H, mask = self._fit(src, dst, "similarity")  # noqa: N806
        if H is None or mask is None:
            return FlowResult(None, 0.0, n, 0)
        ninl = int(mask.sum())
        if seed is not None:
            H = H @ seed  # noqa: N806
        return FlowResult(H / H[2, 2], ninl / len(src), len(src), ninl)

    def _fit(
        self, src: np.ndarray, dst: np.ndarray, model: str
    ) -> tuple[np.ndarray | None, np.ndarray | None]:
        cfg = self.cfg
        if model == "homography":
            return cv2.findHomography(
                src, dst, cv2.RANSAC, cfg.ransac_reproj_px, maxIters=cfg.ransac_max_iters, confidence=0.995
            )
        fit = cv2.estimateAffinePartial2D if model == "similarity" else cv2.estimateAffine2D
        A, mask = fit(  # noqa: N806
            src,
            dst,
            method=cv2.RANSAC,
            ransacReprojThreshold=cfg.ransac_reproj_px,
            maxIters=cfg.ransac_max_iters,
            confidence=0.995,
            refineIters=10,
        )
        return (None if A is None else np.vstack([A, [0.0, 0.0, 1.0]])), mask

    # -- Public API ----------------------------------------------------------------------------
    def update(
        self,
        frame: Frame,
        attitude: Attitude | None,
        exclude_boxes: Sequence[np.ndarray] | None = None,
    ) -> Homography:
        """Homography from the previous frame to ``frame``.

        Args:
            frame: the current frame (any size; a size change resets the estimator).
            attitude: attitude at the frame's timestamp, or None when telemetry is missing.
            exclude_boxes: optional xyxy boxes (e.g. the previous frame's tracks or current
                detections) whose surroundings (``exclude_margin_px``) are left out of the flow fit:
                moving targets are not background. With an IMU seed each box is also excluded where
                the camera rotation moves it, so previous-frame boxes work during a pan.

        Returns:
            The homography with the cue that produced it (``source``) and the flow RANSAC
            inlier ratio (0 when flow was not used).
        """
        cfg = self.cfg
        img = frame.image
        if img is None or img.ndim < 2 or img.shape[0] < 8 or img.shape[1] < 8:
            self.reset()
            return Homography.identity()
        height, width = img.shape[:2]
        size_changed = self._prev_shape is not None and self._prev_shape != (height, width)
        if size_changed:
            log.info(
                "EgoMotionEstimator: frame size changed %s -> %s, resetting",
                self._prev_shape,
                (height, width),
            )
            self.reset()
        # Lets the caller reset what lives in pixel coordinates of the old size (the tracker).
        self.size_changed = size_changed

        intr = frame.intrinsics
        if (intr.width, intr.height) != (width, height):
            intr = intr.scaled_to(width, height)
        K = intr.K  # noqa: N806

        use_imu = cfg.mode in ("imu", "imu+flow")
        use_flow = cfg.mode in ("flow", "imu+flow")
        self.last_step_deg = math.nan
        R_rep, reason = self._camera_R(attitude) if use_imu else (None, "imu disabled")  # noqa: N806
        Rb = _body_R(attitude) if R_rep is not None and attitude is not None else None  # noqa: N806
        R = R_rep  # noqa: N806
        release = None  # while a servo lag is pending: this frame's homography with all of it taken
        if R_rep is not None and self._lag is not None and self._prev_R is not None:
            if frame.timestamp - self._lag_since <= cfg.gimbal_settle_s:
                # Still slewing: expect it to catch up at the rate flow last measured.
                R = R_rep @ _toward_identity(self._lag, self._lag_rate)  # noqa: N806
                release = rotation_homography(K, self._prev_R, R_rep)
            else:  # settled short of the report: the lag is the report's offset
                R = R_rep @ self._lag  # noqa: N806
        H_imu, imu_reason = (  # noqa: N806
            self._imu_homography(K, R, Rb, attitude, frame.timestamp) if use_imu else (None, "imu disabled")
        )
        self.last_imu_reason = reason or imu_reason

        cur_small = None
        if use_flow:
            cur_small = self._small_grey(img, width, height)

        result = Homography.identity()
        if self._prev_shape is not None and cfg.mode != "none":
            result = self._decide(cur_small, H_imu, release, exclude_boxes, width, height, intr)
        R = self._follow_lag(result, K, R_rep, R, release is not None, frame.timestamp)  # noqa: N806

        # Keep this frame as the reference for the next one.
        self._prev_shape = (height, width)
        self._prev_small = cur_small
        self._prev_R = R
        self._prev_Rb = Rb
        if attitude is not None and R is not None:
            self._prev_att_t = attitude.timestamp
        self._prev_frame_t = frame.timestamp
        return result

    def _follow_lag(
        self,
        result: Homography,
        K: np.ndarray,  # noqa: N803
        R_rep: np.ndarray | None,  # noqa: N803
        R_pred: np.ndarray | None,  # noqa: N803
        pending: bool,
        t: float,
    ) -> np.ndarray | None:
        """This frame's camera rotation (the next frame's IMU cue starts from it), after the decision.

        Where flow refuted a reported step, or measured the camera catching up with one (``pending``:
        a lag still shrinking), it is the rotation flow measured, and the reported rotation times the
        lag that remains; once the lag has settled it is held as the report's offset."""
        cfg = self.cfg
        if R_rep is None or self._prev_R is None or cfg.gimbal_settle_s <= 0:
            self._lag = None
            return R_rep
        # With an IMU cue, flow alone decides a frame only where it refuted the gimbal step.
        refuted = result.source == "flow" and math.isfinite(self.last_step_deg)
        if refuted or (pending and result.source == "imu+flow"):
            R_act = self._prev_R @ rotation_from_homography(K, result.matrix).T  # noqa: N806
            lag = R_rep.T @ R_act
            before = _angle(np.eye(3), self._lag) if self._lag is not None else _angle(self._prev_R, R_rep)
            after = _angle(np.eye(3), lag)
            self._lag_rate = max(0.0, before - after)
            if refuted or self._lag_rate > math.radians(0.05):
                self._lag_since = t  # still on its way
            self._lag = lag if after > math.radians(0.2) else None
            return R_act
        if self._lag is not None and (pending or result.source == "identity" or result.source == "flow"):
            # Taken at once (no flow saw the rest of the slew), or no IMU cue this frame.
            self._lag = None
            return R_rep
        return R_pred  # the reported rotation, times the settled offset where one is held

    def _small_grey(self, img: np.ndarray, width: int, height: int) -> np.ndarray:
        if img.ndim == 2:
            grey = img
        elif img.shape[2] == 1:
            grey = img[:, :, 0]
        else:
            grey = cv2.cvtColor(img, cv2.COLOR_BGRA2GRAY if img.shape[2] == 4 else cv2.COLOR_BGR2GRAY)
        if grey.dtype == np.uint16:
            grey = (grey >> 8).astype(np.uint8)
        elif grey.dtype != np.uint8:
            # A fixed mapping (not per-frame min/max) keeps brightness constant between frames.
            g = np.nan_to_num(grey.astype(np.float32), nan=0.0, posinf=0.0, neginf=0.0)
            scale = 255.0 if float(g.max(initial=0.0)) <= 1.0 else 1.0
            grey = np.clip(g * scale, 0, 255).astype(np.uint8)
        scale = min(self.cfg.flow_scale, self.cfg.flow_max_width_px / width)
        ws = max(8, round(width * scale))
        hs = max(8, round(height * scale))
        return cv2.resize(grey, (ws, hs), interpolation=cv2.INTER_AREA)

    def _healthy(self, flow: FlowResult) -> bool:
        """A flow fit to trust: sane, with enough inliers in number and share."""
        cfg = self.cfg
        return (
            flow.matrix is not None
            and _sane(flow.matrix)
            and flow.num_inliers >= cfg.min_inliers
            and flow.inlier_ratio >= cfg.min_inlier_ratio
        )

    def _decide(
        self,
        cur_small: np.ndarray | None,
        H_imu: np.ndarray | None,  # noqa: N803
        release: np.ndarray | None,
        exclude_boxes: Sequence[np.ndarray] | None,
        width: int,
        height: int,
        intr: CameraIntrinsics,
    ) -> Homography:
        cfg = self.cfg
        self.last_disagreement_px = math.nan
        flow: FlowResult | None = None
        if cur_small is not None and self._prev_small is not None:
            seed = H_imu if (cfg.seed_with_imu and H_imu is not None) else None
            flow = self._flow_homography(cur_small, seed, exclude_boxes, width, height)
            self.last_flow = flow
        flow_ok = flow is not None and self._healthy(flow)
        if H_imu is not None and flow_ok:
            assert flow is not None and flow.matrix is not None
            d = corner_disagreement(flow.matrix, H_imu, width, height)
            self.last_disagreement_px = d
            # A servo still slewing may catch up by anything up to the rest of its lag this frame.
            slack = corner_disagreement(H_imu, release, width, height) if release is not None else 0.0
            if d <= cfg.gate_px + slack:
                return Homography(flow.matrix, "imu+flow", flow.inlier_ratio)
        if H_imu is not None and release is not None:
            # A servo lag and no flow that sees the camera's motion: the rest of the step at once.
            return Homography(release, "imu", flow.inlier_ratio if flow is not None else 0.0)
        if H_imu is not None and math.isfinite(self.last_step_deg) and flow is not None:
            # The seeded flow did not confirm the gimbal step (after a real one the views seldom
            # overlap). Flow of its own that finds the frames continuous says it did not happen.
            assert cur_small is not None
            check = self._flow_homography(cur_small, None, exclude_boxes, width, height)
            if self._healthy(check) and corner_disagreement(check.matrix, H_imu, width, height) > cfg.gate_px:
                self.last_flow = check
                self.last_imu_reason = f"gimbal step {self.last_step_deg:.1f} deg refuted by flow"
                return Homography(check.matrix, "flow", check.inlier_ratio)
            return Homography(H_imu, "imu", flow.inlier_ratio if flow is not None else 0.0)
        if H_imu is not None:
            # No flow, or flow that locked onto something other than the background (a big moving
            # target) and disagrees.
            return Homography(H_imu, "imu", flow.inlier_ratio if flow is not None else 0.0)
        if flow_ok:
            assert flow is not None and flow.matrix is not None
            return Homography(flow.matrix, "flow", flow.inlier_ratio)
        return Homography(np.eye(3), "identity", flow.inlier_ratio if flow is not None else 0.0)
