"""One frame of the world through one camera: background, occluders, targets, ground truth."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import cv2
import numpy as np

from perception.types import GTObject
from sim_fixtures.background import Background
from sim_fixtures.raster import (
    SCALE,
    SHIFT,
    Camera,
    Lighting,
    Shape2D,
    cull,
    draw_shape,
    encode_temp,
    project_prims,
)
from sim_fixtures.shapes import Prim, TargetModel
from sim_fixtures.trajectories import Path, body_frame

MIN_BLOB_PX = 2.2  # targets smaller than this render as an anti-aliased blob


@dataclass
class Target:
    """A flying object with a track id, a model and a trajectory."""

    track_id: int
    model: TargetModel
    path: Path
    active_from: float = -math.inf
    active_to: float = math.inf

    def pose(self, t: float) -> tuple[np.ndarray, np.ndarray]:
        kind = (
            "multirotor"
            if (
                self.model.class_name == "helicopter"
                or (self.model.class_name == "drone" and self.model.variant != 3)
            )
            else "fixed"
        )
        R = body_frame(self.path.velocity(t), self.path.acceleration(t), kind, self.model.phase)  # noqa: N806
        return self.path(t), R


@dataclass
class Scene:
    """Everything in the world: background, static occluders and targets."""

    background: Background
    lighting: Lighting
    occluders: list[Prim] = field(default_factory=list)
    targets: list[Target] = field(default_factory=list)

    def render(
        self, cam: Camera, t: float, frame_index: int = 0
    ) -> tuple[np.ndarray, np.ndarray, list[GTObject]]:
        """Return the BGRT buffer (H x W x 4 uint8), the id buffer and the visible-extent ground truth."""
        W, H = cam.width, cam.height  # noqa: N806
        buf = self.background.render(cam, t)
        ids = np.zeros((H, W), np.uint16)
        # All primitives (visible occluders and resolved targets) are projected in one vectorised call.
        all_prims = [self.occluders[i] for i in self._visible_occluders(cam)]
        target_ids: set[int] = set()
        blobs: list[tuple[float, Target, np.ndarray, float, list[Prim]]] = []
        for tg in self.targets:
            if not (tg.active_from <= t <= tg.active_to):
                continue
            pos, R = tg.pose(t)  # noqa: N806
            pc = cam.to_cam(pos[None])[0]
            if pc[2] < 0.5:
                continue
            size_px = tg.model.size_m * cam.K[0, 0] / pc[2]
            u = cam.K[0, 0] * pc[0] / pc[2] + cam.K[0, 2]
            v = cam.K[1, 1] * pc[1] / pc[2] + cam.K[1, 2]
            margin = size_px + 4
            if u < -margin or v < -margin or u > W + margin or v > H + margin:
                continue
            prims = tg.model.prims(t, pos, R, tg.track_id)
            if size_px < MIN_BLOB_PX:
                blobs.append((float(np.linalg.norm(pos - cam.C)), tg, np.array([u, v]), size_px, prims))
                continue
            all_prims.extend(prims)
            target_ids.add(tg.track_id)
        projected = project_prims(all_prims, cam, self.lighting)
        # Targets keep their off-image parts too, so visibility counts truncation at the border.
        per_target: dict[int, list[Shape2D]] = {tid: [] for tid in target_ids}
        for sh in projected:
            if sh.obj_id in per_target:
                per_target[sh.obj_id].append(sh)
        shapes = cull(projected, W, H)
        shapes.sort(key=lambda s: s.depth)
        blob_shapes = [_blob_shape(b, cam, self.lighting) for b in blobs]
        for s in shapes:
            draw_shape(buf, ids, s)
        # Blobs are tiny and far: draw them last except where a nearer occluder already covers them.
        for (dist, tg, uv, size_px, _), bs in zip(blobs, blob_shapes, strict=True):
            _draw_blob(buf, ids, tg.track_id, uv, size_px, bs, dist, shapes)
        self.background.add_glare(buf, cam)
        gt = self._ground_truth(cam, t, ids, per_target, blobs, frame_index)
        return buf, ids, gt

    def _visible_occluders(self, cam: Camera) -> np.ndarray:
        """Indices of occluder primitives that may be visible (vectorised frustum and size culling)."""
        if not self.occluders:
            return np.zeros(0, int)
        if getattr(self, "_occ_n", -1) != len(self.occluders):
            self._occ_c = np.array([p.center for p in self.occluders])
            self._occ_r = np.array([float(np.linalg.norm(p.axes, axis=0).sum()) for p in self.occluders])
            self._occ_n = len(self.occluders)
        pc = (self._occ_c - cam.C) @ cam.R_ned_from_cam
        r = self._occ_r
        z = pc[:, 2]
        tx = cam.width / 2 / cam.K[0, 0]
        ty = cam.height / 2 / cam.K[1, 1]
        zp = np.maximum(z, 1e-3)
        keep = (z + r > 0.2) & (np.abs(pc[:, 0]) < z * tx + 1.5 * r) & (np.abs(pc[:, 1]) < z * ty + 1.5 * r)
        keep &= (r * cam.K[0, 0] / zp > 0.3) | (z < r)
        return np.flatnonzero(keep)

    def _ground_truth(
        self,
        cam: Camera,
        t: float,
        ids: np.ndarray,
        per_target: dict[int, list[Shape2D]],
        blobs: list,
        frame_index: int,
    ) -> list[GTObject]:
        W, H = cam.width, cam.height  # noqa: N806
        out = []
        by_id = {tg.track_id: tg for tg in self.targets}
        for tid, ts in per_target.items():
            if not ts:
                continue
            x1 = math.floor(min(s.bbox[0] for s in ts)) - 1
            y1 = math.floor(min(s.bbox[1] for s in ts)) - 1
            x2 = math.ceil(max(s.bbox[2] for s in ts)) + 1
            y2 = math.ceil(max(s.bbox[3] for s in ts)) + 1
            cx1, cy1, cx2, cy2 = max(0, x1), max(0, y1), min(W, x2), min(H, y2)
            if cx2 <= cx1 or cy2 <= cy1:
                continue
            roi = ids[cy1:cy2, cx1:cx2] == tid
            vis = int(roi.sum())
            if vis == 0:
                continue
            # Unoccluded, un-clipped silhouette for the visibility ratio (capped for very near targets).
            fw, fh = min(x2 - x1, 4 * W), min(y2 - y1, 4 * H)
            full = np.zeros((fh, fw), np.uint16)
            for s in ts:
                draw_shape(None, full, s, offset=(x1, y1), aa=False)
            total = max(int((full == tid).sum()), vis)
            ys, xs = np.nonzero(roi)
            tg = by_id[tid]
            pos = tg.path(t)
            out.append(
                GTObject(
                    frame_index,
                    tid,
                    tg.model.class_name,
                    (
                        float(cx1 + xs.min()),
                        float(cy1 + ys.min()),
                        float(cx1 + xs.max() + 1),
                        float(cy1 + ys.max() + 1),
                    ),
                    float(np.linalg.norm(pos - cam.C)),
                    min(1.0, vis / total),
                )
            )
        for dist, tg, _uv, _size, _ in blobs:
            ys, xs = self._blob_pixels(ids, tg.track_id, _uv)
            if len(xs) == 0:
                continue
            out.append(
                GTObject(
                    frame_index,
                    tg.track_id,
                    tg.model.class_name,
                    (float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1)),
                    dist,
                    1.0,
                )
            )
        out.sort(key=lambda g: g.track_id)
        return out

    @staticmethod
    def _blob_pixels(ids: np.ndarray, tid: int, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        H, W = ids.shape  # noqa: N806
        x0, y0 = max(0, int(uv[0]) - 3), max(0, int(uv[1]) - 3)
        x1, y1 = min(W, int(uv[0]) + 4), min(H, int(uv[1]) + 4)
        if x1 <= x0 or y1 <= y0:
            return np.array([], int), np.array([], int)
        ys, xs = np.nonzero(ids[y0:y1, x0:x1] == tid)
        return ys + y0, xs + x0


def _blob_shape(b: tuple, cam: Camera, light: Lighting) -> tuple[tuple, float]:
    """Mean colour/temperature of a tiny target's parts, weighted by size (hot parts weigh more in IR)."""
    dist, tg, _uv, _size, prims = b
    w = np.array([float(np.prod(np.linalg.norm(p.axes, axis=0))) ** (1 / 3) for p in prims]) + 1e-9
    col = np.array([p.color for p in prims], float)
    temp = np.array([p.temp for p in prims], float)
    c = (col * w[:, None]).sum(0) / w.sum() * 0.8
    tv = 0.5 * (temp * w).sum() / w.sum() + 0.5 * temp.max()
    f = math.exp(-dist / light.visibility_m)
    fi = math.exp(-dist / light.ir_visibility_m)
    c = c * f + light.haze_bgr * (1 - f)
    tv = light.air_temp_c + (tv - light.air_temp_c) * fi
    return (float(c[0]), float(c[1]), float(c[2]), float(encode_temp(tv))), float(tv)


def _draw_blob(
    buf: np.ndarray,
    ids: np.ndarray,
    tid: int,
    uv: np.ndarray,
    size_px: float,
    bs: tuple,
    dist: float,
    shapes: list[Shape2D],
) -> None:
    H, W = ids.shape  # noqa: N806
    xi, yi = int(math.floor(uv[0])), int(math.floor(uv[1]))
    if not (0 <= xi < W and 0 <= yi < H):
        return
    if ids[yi, xi] != 0:
        # Something already drawn there: only draw over it when that thing is farther away.
        occ = [s for s in shapes if s.obj_id == ids[yi, xi]]
        if occ and -occ[0].depth < dist:
            return
    color, _ = bs
    # Sub-pixel blob: a 1 px core plus anti-aliased fringe; fainter when the target is smaller.
    alpha = float(np.clip(0.45 + 0.35 * size_px, 0.45, 1.0))
    x0, y0 = max(0, xi - 2), max(0, yi - 2)
    x1, y1 = min(W, xi + 3), min(H, yi + 3)
    patch = buf[y0:y1, x0:x1].astype(np.float32)
    layer = np.zeros_like(patch)
    mask = np.zeros(patch.shape[:2], np.float32)
    r = max(0.6, size_px / 2)
    cx, cy = uv[0] - 0.5 - x0, uv[1] - 0.5 - y0
    cv2.circle(
        mask,
        (int(round(cx * SCALE)), int(round(cy * SCALE))),
        int(round(r * SCALE)),
        1.0,
        -1,
        cv2.LINE_AA,
        SHIFT,
    )
    mask = np.clip(mask * alpha, 0, 1)
    layer[:] = color
    out = patch * (1 - mask[..., None]) + layer * mask[..., None]
    # The temperature channel: hot engines stay visible even when the blob is faint in RGB.
    out[..., 3] = patch[..., 3] * (1 - np.clip(mask * 1.5, 0, 1)) + color[3] * np.clip(mask * 1.5, 0, 1)
    buf[y0:y1, x0:x1] = np.clip(out, 0, 255).astype(np.uint8)
    sub = ids[y0:y1, x0:x1]
    sub[(mask >= 0.25) & (sub == 0)] = tid
    sub[yi - y0, xi - x0] = tid
