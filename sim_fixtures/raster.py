"""Pinhole projection and painter's-order rasterisation of boxes and ellipsoids.

The frame buffer is H x W x 4 uint8: B, G, R and an encoded temperature channel (see
:func:`encode_temp`), drawn in one pass. An id buffer (uint16) is drawn with the same primitives in
the same order without anti-aliasing; the visible pixels of a target are where the id buffer holds
its id, which makes the ground-truth boxes occlusion-aware by construction.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np

from sim_fixtures.shapes import AIR_TEMP_C, Prim

SHIFT = 4  # sub-pixel bits for OpenCV drawing
SCALE = float(1 << SHIFT)
NEAR_M = 0.2
OCCLUDER_ID = 60000
TEMP_MIN_C, TEMP_STEP_C = -50.0, 0.5  # temperature channel: (T - TEMP_MIN_C) / TEMP_STEP_C


def encode_temp(temp_c: np.ndarray | float) -> np.ndarray | float:
    """Temperature (deg C) to the 0..255 value stored in the 4th channel (-50 .. 77.5 C)."""
    if isinstance(temp_c, float | int):
        return min(255.0, max(0.0, (float(temp_c) - TEMP_MIN_C) / TEMP_STEP_C))
    return np.clip((np.asarray(temp_c) - TEMP_MIN_C) / TEMP_STEP_C, 0, 255)


def decode_temp(v: np.ndarray) -> np.ndarray:
    return v.astype(np.float32) * TEMP_STEP_C + TEMP_MIN_C


@dataclass(frozen=True)
class Camera:
    """Pose and intrinsics of the camera for one frame."""

    K: np.ndarray  # noqa: N815
    R_ned_from_cam: np.ndarray  # noqa: N815
    C: np.ndarray  # (3,) NED position
    width: int
    height: int

    def to_cam(self, X: np.ndarray) -> np.ndarray:  # noqa: N803
        """NED points (N,3) into the camera frame."""
        return (np.asarray(X) - self.C) @ self.R_ned_from_cam

    def project(self, X: np.ndarray) -> tuple[np.ndarray, np.ndarray]:  # noqa: N803
        """NED points (N,3) to pixel coordinates (N,2) (pixel-corner origin) and depths (N,)."""
        pc = self.to_cam(X)
        z = pc[:, 2]
        zs = np.where(np.abs(z) < 1e-9, 1e-9, z)
        u = self.K[0, 0] * pc[:, 0] / zs + self.K[0, 2]
        v = self.K[1, 1] * pc[:, 1] / zs + self.K[1, 2]
        return np.stack([u, v], 1), z


@dataclass
class Lighting:
    """Sun direction (unit vector towards the sun, NED), haze colour and visibility ranges."""

    sun: np.ndarray
    haze_bgr: np.ndarray
    visibility_m: float = 6000.0
    ir_visibility_m: float = 9000.0
    air_temp_c: float = AIR_TEMP_C


_BOX_SIGNS = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)], dtype=float)
# Faces of the box as (axis, sign, corner indices in cyclic order).
_FACES = []
for _ax in range(3):
    for _sg in (-1, 1):
        idx = [i for i in range(8) if _BOX_SIGNS[i, _ax] == _sg]
        o = [a for a in range(3) if a != _ax]
        # order the 4 corners cyclically in the two other axes
        key = {(-1, -1): 0, (-1, 1): 1, (1, 1): 2, (1, -1): 3}
        idx.sort(key=lambda i, o=o: key[(int(_BOX_SIGNS[i, o[0]]), int(_BOX_SIGNS[i, o[1]]))])
        _FACES.append((_ax, _sg, idx))


def _shade_factor(n: np.ndarray, light: Lighting) -> float:
    return 0.42 + 0.58 * max(0.0, float(n @ light.sun)) + 0.18 * max(0.0, -float(n[2]))


def _fog(color: tuple, temp: float, dist: float, light: Lighting, k: float) -> tuple[tuple, float]:
    f = math.exp(-dist / light.visibility_m)
    fi = math.exp(-dist / light.ir_visibility_m)
    c = tuple(float(color[i]) * k * f + float(light.haze_bgr[i]) * (1 - f) for i in range(3))
    return c, light.air_temp_c + (temp - light.air_temp_c) * fi


@dataclass
class Shape2D:
    """A projected primitive ready to draw: polygons or an ellipse, with colour and depth."""

    depth: float
    obj_id: int
    polys: list[tuple[np.ndarray, tuple]]  # (int32 Nx2 shifted points, BGRT colour)
    ellipse: tuple | None = None  # (center, axes, angle, BGRT colour) in shifted units
    bbox: tuple[float, float, float, float] = (0, 0, 0, 0)
    highlight: tuple | None = None  # a smaller, brighter ellipse on the sun-lit side (colour only)
    alpha: float = 1.0  # translucent shapes are blended into the colour buffer


def _clip_project(poly_cam: np.ndarray, K: np.ndarray) -> np.ndarray | None:  # noqa: N803
    """Clip a convex polygon (camera frame) to z >= NEAR_M (Sutherland-Hodgman) and project it."""
    out = []
    n = len(poly_cam)
    for i in range(n):
        a, b = poly_cam[i], poly_cam[(i + 1) % n]
        ina, inb = a[2] >= NEAR_M, b[2] >= NEAR_M
        if ina:
            out.append(a)
        if ina != inb:
            s = (NEAR_M - a[2]) / (b[2] - a[2])
            out.append(a + s * (b - a))
    if len(out) < 3:
        return None
    q = np.array(out)
    # Far from the image, coordinates are clamped (OpenCV needs them within int32 after shifting).
    u = np.clip(K[0, 0] * q[:, 0] / q[:, 2] + K[0, 2], -1e5, 1e5)
    v = np.clip(K[1, 1] * q[:, 1] / q[:, 2] + K[1, 2], -1e5, 1e5)
    return np.stack([u, v], 1)


def project_prim(p: Prim, cam: Camera, light: Lighting) -> Shape2D | None:
    """Project one primitive; ``None`` when it is behind the camera or crosses the near plane."""
    rel = p.center - cam.C
    dist = float(np.linalg.norm(rel))
    radius = float(np.linalg.norm(p.axes, axis=0).sum())
    zc = float(rel @ cam.R_ned_from_cam[:, 2])
    if zc + radius < NEAR_M:
        return None
    if p.kind == "box":
        corners = p.center + _BOX_SIGNS @ p.axes.T
        pc = cam.to_cam(corners)
        if pc[:, 2].max() < NEAR_M:
            return None
        clipped = pc[:, 2].min() < NEAR_M
        uv, _ = cam.project(corners)
        pts = np.round(uv * SCALE).astype(np.int32)
        polys = []
        all_uv = [] if clipped else [uv]
        for ax, sg, idx in _FACES:
            nrm = p.axes[:, ax] * sg
            nn = float(np.linalg.norm(nrm))
            if nn < 1e-12:
                continue
            nrm = nrm / nn
            fc = p.center + p.axes[:, ax] * sg
            if float(nrm @ (fc - cam.C)) >= 0:  # back face
                continue
            base = p.top_color if (p.top_color is not None and nrm[2] < -0.7) else p.color
            col, temp = _fog(
                base,
                p.temp + (8.0 if nrm[2] < -0.7 and p.top_color else 0.0),
                dist,
                light,
                _shade_factor(nrm, light),
            )
            bgrt = (*col, float(encode_temp(temp)))
            if clipped:
                face_uv = _clip_project(pc[idx], cam.K)
                if face_uv is None:
                    continue
                all_uv.append(face_uv)
                polys.append((np.round(face_uv * SCALE).astype(np.int32), bgrt))
            else:
                polys.append((pts[idx], bgrt))
        if not polys:
            return None
        a = np.concatenate(all_uv)
        return Shape2D(
            -dist, p.obj_id, polys, None, (a[:, 0].min(), a[:, 1].min(), a[:, 0].max(), a[:, 1].max())
        )
    if zc - float(np.linalg.norm(p.axes, axis=0).max()) < NEAR_M:
        return None
    # Ellipsoid: project its dual quadric to the dual conic C* = P Q* P^T.
    R_cn = cam.R_ned_from_cam.T  # noqa: N806
    P = cam.K @ np.hstack([R_cn, (-R_cn @ cam.C)[:, None]])  # noqa: N806
    T = np.eye(4)  # noqa: N806
    T[:3, :3] = p.axes
    T[:3, 3] = p.center
    Qs = T @ np.diag([1.0, 1.0, 1.0, -1.0]) @ T.T  # noqa: N806
    Cs = P @ Qs @ P.T  # noqa: N806
    if abs(Cs[2, 2]) < 1e-12:
        return None
    Cs = Cs / (-Cs[2, 2])  # noqa: N806
    x0 = -Cs[:2, 2]
    M = Cs[:2, :2] + np.outer(x0, x0)  # noqa: N806
    w, V = np.linalg.eigh(M)  # noqa: N806
    if w[0] <= 0:
        return None
    a, b = math.sqrt(w[1]), math.sqrt(w[0])
    ang = math.degrees(math.atan2(V[1, 1], V[0, 1]))
    view = rel / max(dist, 1e-9)
    col, temp = _fog(p.color, p.temp, dist, light, _shade_factor(-view, light))
    ell = (
        (int(round(x0[0] * SCALE)), int(round(x0[1] * SCALE))),
        (max(1, int(round(a * SCALE))), max(1, int(round(b * SCALE)))),
        ang,
        (*col, float(encode_temp(temp))),
    )
    return Shape2D(-dist, p.obj_id, [], ell, (x0[0] - a, x0[1] - a, x0[0] + a, x0[1] + a))


def _draw_translucent(buf: np.ndarray, s: Shape2D) -> None:
    """Blend a shape into ``buf`` with its alpha (only its bounding box is touched)."""
    H, W = buf.shape[:2]  # noqa: N806
    x0, y0 = max(0, int(math.floor(s.bbox[0])) - 1), max(0, int(math.floor(s.bbox[1])) - 1)
    x1, y1 = min(W, int(math.ceil(s.bbox[2])) + 2), min(H, int(math.ceil(s.bbox[3])) + 2)
    if x1 <= x0 or y1 <= y0:
        return
    roi = buf[y0:y1, x0:x1]
    layer = roi.copy()
    opaque = Shape2D(s.depth, s.obj_id, s.polys, s.ellipse, s.bbox, None, 1.0)
    draw_shape(layer, None, opaque, offset=(x0, y0))
    cv2.addWeighted(layer, s.alpha, roi, 1.0 - s.alpha, 0.0, dst=roi)


def draw_shape(
    buf: np.ndarray, ids: np.ndarray | None, s: Shape2D, offset: tuple[int, int] = (0, 0), aa: bool = True
) -> None:
    """Draw a projected primitive into the colour buffer (anti-aliased) and the id buffer."""
    if s.alpha < 1.0 and buf is not None:
        _draw_translucent(buf, s)
        buf = None
    ox, oy = int(offset[0] * SCALE), int(offset[1] * SCALE)
    lt = cv2.LINE_AA if aa else cv2.LINE_8
    for pts, col in s.polys:
        q = pts - np.array([ox, oy], np.int32) if (ox or oy) else pts
        if buf is not None:
            cv2.fillConvexPoly(buf, q, col, lt, SHIFT)
        if ids is not None:
            cv2.fillConvexPoly(ids, q, s.obj_id, cv2.LINE_8, SHIFT)
    if s.ellipse is not None:
        (cx, cy), axes, ang, col = s.ellipse
        c = (cx - ox, cy - oy)
        if buf is not None:
            cv2.ellipse(buf, c, axes, ang, 0, 360, col, -1, lt, SHIFT)
            if s.highlight is not None:
                (hx, hy), haxes, hang, hcol = s.highlight
                cv2.ellipse(buf, (hx - ox, hy - oy), haxes, hang, 0, 360, hcol, -1, lt, SHIFT)
        if ids is not None:
            cv2.ellipse(ids, c, axes, ang, 0, 360, s.obj_id, -1, cv2.LINE_8, SHIFT)


def cull(shapes: list[Shape2D], width: int, height: int) -> list[Shape2D]:
    return [
        s
        for s in shapes
        if s.bbox[2] >= -1 and s.bbox[3] >= -1 and s.bbox[0] <= width + 1 and s.bbox[1] <= height + 1
    ]


def project_prims(prims: list[Prim], cam: Camera, light: Lighting) -> list[Shape2D]:
    """Vectorised :func:`project_prim` for many primitives (same results, much less Python per primitive)."""
    if not prims:
        return []
    out: list[Shape2D] = []
    boxes = [p for p in prims if p.kind == "box"]
    ells = [p for p in prims if p.kind != "box"]
    Rnc = cam.R_ned_from_cam  # noqa: N806
    fx, fy, cx, cy = cam.K[0, 0], cam.K[1, 1], cam.K[0, 2], cam.K[1, 2]
    if boxes:
        c = np.array([p.center for p in boxes])  # (N, 3)
        A = np.array([p.axes for p in boxes])  # (N, 3, 3)  # noqa: N806
        corners = c[:, None, :] + np.einsum("kj,nij->nki", _BOX_SIGNS, A)  # (N, 8, 3)
        pc = (corners - cam.C) @ Rnc
        z = pc[..., 2]
        zmin, zmax = z.min(axis=1), z.max(axis=1)
        zs = np.where(np.abs(z) < 1e-9, 1e-9, z)
        uv = np.stack([fx * pc[..., 0] / zs + cx, fy * pc[..., 1] / zs + cy], -1)  # (N, 8, 2)
        pts_all = np.round(uv * SCALE).astype(np.int64)
        dist = np.linalg.norm(c - cam.C, axis=1)
        fog = np.exp(-dist / light.visibility_m)
        fog_ir = np.exp(-dist / light.ir_visibility_m)
        # Per-face normals (N, 6, 3), visibility and shading.
        nrm = np.concatenate(
            [A.transpose(0, 2, 1) * -1.0, A.transpose(0, 2, 1)], axis=1
        )  # faces (ax,-),(ax,+)
        order = [0, 3, 1, 4, 2, 5]  # -> (ax0-, ax0+, ax1-, ax1+, ax2-, ax2+) like _FACES
        nrm = nrm[:, order]
        nlen = np.linalg.norm(nrm, axis=2)
        nun = nrm / np.maximum(nlen, 1e-12)[..., None]
        fc = c[:, None, :] + nrm
        vis = ((nun * (fc - cam.C)).sum(axis=2) < 0) & (nlen > 1e-12)
        shade = 0.42 + 0.58 * np.maximum(0.0, nun @ light.sun) + 0.18 * np.maximum(0.0, -nun[..., 2])
        haze = np.asarray(light.haze_bgr, float)
        for i, p in enumerate(boxes):
            if zmax[i] < NEAR_M:
                continue
            if zmin[i] < NEAR_M or np.abs(pts_all[i]).max() > 2**30:
                s = project_prim(p, cam, light)  # crosses the near plane: clip per face
                if s is not None:
                    out.append(s)
                continue
            polys = []
            base = np.asarray(p.color, float)
            top = None if p.top_color is None else np.asarray(p.top_color, float)
            pts_i = pts_all[i].astype(np.int32)
            for f, (_ax, _sg, idx) in enumerate(_FACES):
                if not vis[i, f]:
                    continue
                is_top = top is not None and nun[i, f, 2] < -0.7
                col = (top if is_top else base) * shade[i, f] * fog[i] + haze * (1 - fog[i])
                temp = light.air_temp_c + (p.temp + (8.0 if is_top else 0.0) - light.air_temp_c) * fog_ir[i]
                polys.append(
                    (pts_i[idx], (float(col[0]), float(col[1]), float(col[2]), float(encode_temp(temp))))
                )
            if polys:
                u, v = uv[i, :, 0], uv[i, :, 1]
                out.append(
                    Shape2D(-float(dist[i]), p.obj_id, polys, None, (u.min(), v.min(), u.max(), v.max()))
                )
    if ells:
        c = np.array([p.center for p in ells])
        A = np.array([p.axes for p in ells])  # noqa: N806
        rel = c - cam.C
        dist = np.linalg.norm(rel, axis=1)
        zc = rel @ Rnc[:, 2]
        rmax = np.linalg.norm(A, axis=1).max(axis=1)
        R_cn = Rnc.T  # noqa: N806
        P = cam.K @ np.hstack([R_cn, (-R_cn @ cam.C)[:, None]])  # noqa: N806
        n = len(ells)
        T = np.zeros((n, 4, 4))  # noqa: N806
        T[:, :3, :3] = A
        T[:, :3, 3] = c
        T[:, 3, 3] = 1.0
        D = np.diag([1.0, 1.0, 1.0, -1.0])  # noqa: N806
        Cs = P @ (T @ D @ T.transpose(0, 2, 1)) @ P.T  # noqa: N806
        c33 = Cs[:, 2, 2]
        ok = (zc - rmax >= NEAR_M) & (np.abs(c33) > 1e-12)
        Cs = Cs / np.where(ok, -c33, 1.0)[:, None, None]  # noqa: N806
        x0 = -Cs[:, :2, 2]
        M = Cs[:, :2, :2] + x0[:, :, None] * x0[:, None, :]  # noqa: N806
        w, V = np.linalg.eigh(M)  # noqa: N806
        ok &= w[:, 0] > 0
        a = np.sqrt(np.maximum(w[:, 1], 0))
        b = np.sqrt(np.maximum(w[:, 0], 0))
        ang = np.degrees(np.arctan2(V[:, 1, 1], V[:, 0, 1]))
        view = -rel / np.maximum(dist, 1e-9)[:, None]
        shade = 0.42 + 0.58 * np.maximum(0.0, view @ light.sun) + 0.18 * np.maximum(0.0, -view[:, 2])
        fog = np.exp(-dist / light.visibility_m)
        fog_ir = np.exp(-dist / light.ir_visibility_m)
        haze = np.asarray(light.haze_bgr, float)
        sun_c = R_cn @ light.sun  # sun direction in the camera frame
        s2 = sun_c[:2] / max(float(np.linalg.norm(sun_c[:2])), 1e-6)
        front_lit = 0.5 + 0.5 * max(0.0, -float(sun_c[2]))  # sun behind the camera: strong highlight
        for i, p in enumerate(ells):
            if not ok[i]:
                continue
            base = np.asarray(p.color, float)
            col = base * (shade[i] * 0.85) * fog[i] + haze * (1 - fog[i])
            temp = light.air_temp_c + (p.temp - light.air_temp_c) * fog_ir[i]
            if max(abs(x0[i, 0]), abs(x0[i, 1]), a[i]) * SCALE > 2**30:
                continue
            ell = (
                (int(round(x0[i, 0] * SCALE)), int(round(x0[i, 1] * SCALE))),
                (max(1, int(round(a[i] * SCALE))), max(1, int(round(b[i] * SCALE)))),
                float(ang[i]),
                (float(col[0]), float(col[1]), float(col[2]), float(encode_temp(temp))),
            )
            hl = None
            if b[i] >= 3.0:
                # Lambert-like gradient in two steps: a brighter inner ellipse towards the sun.
                k = min(1.6, shade[i] + 0.4 * front_lit)
                hcol = np.minimum(base * k, 255.0) * fog[i] + haze * (1 - fog[i])
                off = 0.3 * b[i]
                hl = (
                    (
                        int(round((x0[i, 0] + s2[0] * off) * SCALE)),
                        int(round((x0[i, 1] + s2[1] * off) * SCALE)),
                    ),
                    (max(1, int(round(a[i] * 0.6 * SCALE))), max(1, int(round(b[i] * 0.6 * SCALE)))),
                    float(ang[i]),
                    (float(hcol[0]), float(hcol[1]), float(hcol[2]), float(encode_temp(temp))),
                )
            out.append(
                Shape2D(
                    -float(dist[i]),
                    p.obj_id,
                    [],
                    ell,
                    (x0[i, 0] - a[i], x0[i, 1] - a[i], x0[i, 0] + a[i], x0[i, 1] + a[i]),
                    None if p.alpha < 1.0 else hl,
                    p.alpha,
                )
            )
    return out
