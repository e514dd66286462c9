"""Procedural sky panorama and ground plane, looked up per pixel through the camera pose.

Every pixel's viewing ray is rotated into NED with the frame's camera rotation: rays above the
horizon sample an equirectangular sky panorama (gradient, clouds, sun); rays below it hit the
ground plane at z = 0 and sample a ground texture at the hit point's (north, east). Background
motion in the images is therefore exactly the motion the pose implies (pure rotation moves the sky
by H = K R K^-1; translation gives correct ground parallax).

Both sources carry four channels: B, G, R and the encoded temperature (see ``raster.encode_temp``).
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import cv2
import numpy as np

from sim_fixtures.raster import Camera, encode_temp


def _grid_up(g: np.ndarray, w: int, h: int, wrap_x: bool) -> np.ndarray:
    """Cubic upsampling of a random grid to (h, w), periodic in x when ``wrap_x``."""
    if not wrap_x:
        return cv2.resize(g, (w, h), interpolation=cv2.INTER_CUBIC)
    gh, gw = g.shape
    pad = 2
    gp = np.concatenate([g[:, -pad:], g, g[:, :pad]], axis=1)
    big_w = int(round(w * (gw + 2 * pad) / gw))
    up = cv2.resize(gp, (big_w, h), interpolation=cv2.INTER_CUBIC)
    x0 = int(round(w * pad / gw))
    layer = up[:, x0 : x0 + w]
    if layer.shape[1] < w:
        layer = np.pad(layer, ((0, 0), (0, w - layer.shape[1])), mode="edge")
    return layer


def fbm(
    rng: np.random.Generator,
    h: int,
    w: int,
    base_cells: int,
    octaves: int,
    persistence: float = 0.5,
    wrap_x: bool = True,
) -> np.ndarray:
    """Fractal value noise in [0, 1] (periodic in x when ``wrap_x``).

    Built coarse to fine: each octave is rendered at ~8 px per cell and the running sum is upsampled
    as it goes, so the cost is a small multiple of one full-resolution resize.
    """
    acc: np.ndarray | None = None
    amp, total = 1.0, 0.0
    cells = base_cells
    for _ in range(octaves):
        if cells > w:
            break
        gw = max(2, cells)
        gh = max(2, int(round(cells * h / w)))
        g = rng.random((gh, gw)).astype(np.float32)
        rw = min(w, gw * 8)
        rh = max(2, min(h, int(round(rw * h / w))))
        layer = _grid_up(g, rw, rh, wrap_x)
        if acc is None:
            acc = amp * layer
        else:
            if acc.shape != (rh, rw):
                acc = cv2.resize(acc, (rw, rh), interpolation=cv2.INTER_LINEAR)
            acc += amp * layer
        total += amp
        amp *= persistence
        cells *= 2
    if acc.shape != (h, w):
        acc = cv2.resize(acc, (w, h), interpolation=cv2.INTER_LINEAR)
    return np.clip(acc / total, 0, 1)


def _smoothstep(e0: float, e1: float, x: np.ndarray) -> np.ndarray:
    t = np.clip((x - e0) / (e1 - e0), 0, 1)
    return t * t * (3 - 2 * t)


@dataclass(frozen=True)
class SkyParams:
    """Appearance of the sky; all randomisable for training samples."""

    seed: int = 0
    sun_az: float = 2.2  # rad from north
    sun_el: float = 0.6  # rad
    cloud_cover: float = 0.45  # 0 clear .. 1 overcast
    zenith_bgr: tuple[float, float, float] = (190.0, 120.0, 50.0)
    horizon_bgr: tuple[float, float, float] = (235.0, 220.0, 205.0)
    cloud_drift_rad_s: float = 0.0012
    width: int = 2048


@functools.lru_cache(maxsize=12)
def sky_panorama(p: SkyParams) -> np.ndarray:
    """Equirectangular sky (rows: elevation +pi/2 .. -pi/2; columns: azimuth 0 .. 2 pi), BGR + temperature."""
    W = p.width  # noqa: N806
    H = W // 2  # noqa: N806
    rng = np.random.default_rng(p.seed)
    el = (math.pi / 2 - (np.arange(H, dtype=np.float32) + 0.5) / H * math.pi)[:, None]
    az = ((np.arange(W, dtype=np.float32) + 0.5) / W * 2 * math.pi)[None, :]
    up = np.clip(el, 0, None)
    # Gradient: deep blue at the zenith to a pale haze at the horizon; slightly darker below.
    f = (1.0 - up / (math.pi / 2)) ** 5
    zen = np.array(p.zenith_bgr, np.float32)
    hor = np.array(p.horizon_bgr, np.float32)
    col = zen[None, None, :] * (1 - f[..., None]) + hor[None, None, :] * f[..., None]
    below = np.clip(-el, 0, None)
    col = col * (1 - 0.25 * np.clip(below / 0.5, 0, 1))[..., None]
    col = np.broadcast_to(col, (H, W, 3)).astype(np.float32).copy()
    # Clouds: thresholded fractal noise, with shading from a second noise field.
    n1 = fbm(rng, H, W, 6, 8, 0.55)
    n2 = fbm(rng, H, W, 12, 6, 0.5)
    thr = 0.62 - 0.3 * p.cloud_cover
    dens = _smoothstep(thr, thr + 0.18, n1) * _smoothstep(-0.02, 0.06, el)
    dens = dens * (0.85 + 0.15 * _smoothstep(0.0, 0.5, el))
    shade = 0.68 + 0.32 * n2
    cloud_col = np.stack([248 * shade, 246 * shade, 244 * shade], -1)
    col = col * (1 - dens[..., None]) + cloud_col * dens[..., None]
    # Sun disc and glow.
    sd = np.array(
        [
            math.cos(p.sun_el) * math.cos(p.sun_az),
            math.cos(p.sun_el) * math.sin(p.sun_az),
            math.sin(p.sun_el),
        ],
        np.float32,
    )
    # Angle to the sun on a 4x coarser grid (it is smooth), upsampled.
    el4, az4 = el[1::4], az[:, 1::4]
    dirs_cos = np.cos(el4) * np.cos(az4) * sd[0] + np.cos(el4) * np.sin(az4) * sd[1] + np.sin(el4) * sd[2]
    ang = cv2.resize(
        np.arccos(np.clip(dirs_cos, -1, 1)).astype(np.float32), (W, H), interpolation=cv2.INTER_LINEAR
    )
    glow = 120 * np.exp(-ang / 0.05) + 60 * np.exp(-ang / 0.3)
    glow = glow * (1 - 0.6 * dens)
    col = col + glow[..., None] * np.array([0.85, 0.95, 1.0], np.float32)
    col[ang < 0.0093] = 255.0
    # Temperatures: cold clear sky, warmer towards the horizon and under clouds, very hot sun.
    t_sky = -45.0 + 50.0 * np.clip(1 - up / (math.pi / 2), 0, 1) ** 6 + 5.0 * (below > 0)
    t_cloud = -12.0 + 12.0 * (1 - shade)
    temp = t_sky * (1 - dens) + t_cloud * dens
    temp = np.where(ang < 0.02, 200.0, temp)
    out = np.empty((H, W, 4), np.uint8)
    out[..., :3] = np.clip(col, 0, 255)
    out[..., 3] = encode_temp(np.broadcast_to(temp, (H, W)))
    return out


@dataclass(frozen=True)
class GroundParams:
    """Ground texture parameters."""

    seed: int = 0
    m_per_px: float = 1.0
    size: int = 1024
    palette: int = 0  # 0 summer fields, 1 dry, 2 mixed urban


_PALETTES = [
    [
        ((60, 120, 70), 24.0),
        ((50, 105, 60), 22.0),
        ((70, 150, 140), 30.0),
        ((60, 90, 110), 33.0),
        ((40, 90, 50), 20.0),
    ],
    [
        ((90, 150, 170), 38.0),
        ((80, 130, 150), 36.0),
        ((60, 110, 110), 30.0),
        ((100, 160, 190), 42.0),
        ((50, 100, 80), 26.0),
    ],
    [
        ((110, 110, 110), 40.0),
        ((60, 110, 70), 25.0),
        ((130, 130, 135), 42.0),
        ((70, 90, 100), 33.0),
        ((45, 95, 55), 22.0),
    ],
]


@functools.lru_cache(maxsize=8)
def ground_texture(p: GroundParams) -> list[np.ndarray]:
    """Tileable ground texture (BGR + temperature) as a mip pyramid (each level 4x coarser)."""
    n = p.size
    rng = np.random.default_rng(10_000 + p.seed)
    pal = _PALETTES[p.palette % len(_PALETTES)]
    fields = np.stack([fbm(rng, n, n, 4, 3, 0.5) for _ in range(len(pal))], 0)
    cls = np.argmax(fields, axis=0)
    colors = np.array([c for c, _ in pal], np.float32)
    temps = np.array([t for _, t in pal], np.float32)
    col = colors[cls]
    temp = temps[cls]
    detail = fbm(rng, n, n, 64, 5, 0.6)
    col = col * (0.75 + 0.5 * detail)[..., None]
    temp = temp + 6.0 * (detail - 0.5)
    img = np.empty((n, n, 4), np.uint8)
    img[..., :3] = np.clip(col, 0, 255)
    img[..., 3] = encode_temp(temp)
    # Roads: hot, grey, straight.
    for _ in range(int(rng.integers(1, 4))):
        pt1 = (int(rng.integers(0, n)), 0)
        pt2 = (int(rng.integers(0, n)), n - 1)
        if rng.random() < 0.5:
            pt1, pt2 = (0, pt1[0]), (n - 1, pt2[0])
        cv2.line(img, pt1, pt2, (95, 100, 105, float(encode_temp(45.0))), max(2, int(6 / p.m_per_px)))
    levels = [img]
    while levels[-1].shape[0] >= 16:
        prev = levels[-1]
        levels.append(
            cv2.resize(
                cv2.GaussianBlur(prev, (0, 0), 1.2, borderType=cv2.BORDER_WRAP)
                if hasattr(cv2, "BORDER_WRAP")
                else prev,
                (prev.shape[1] // 4, prev.shape[0] // 4),
                interpolation=cv2.INTER_AREA,
            )
        )
    return levels


def remap_flat(src: np.ndarray, mx: np.ndarray, my: np.ndarray) -> np.ndarray:
    """``cv2.remap`` for flat coordinate lists (N,) -> (N, C), wrapping at the borders."""
    n = len(mx)
    cols = 1024
    rows = (n + cols - 1) // cols
    pad = rows * cols - n
    mxp = np.pad(mx.astype(np.float32), (0, pad)).reshape(rows, cols)
    myp = np.pad(my.astype(np.float32), (0, pad)).reshape(rows, cols)
    out = cv2.remap(src, mxp, myp, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
    return out.reshape(rows * cols, -1)[:n]


@functools.lru_cache(maxsize=48)
def pixel_rays(width: int, height: int, fx: float, fy: float, cx: float, cy: float) -> np.ndarray:
    """Unit rays (camera frame) through the pixel centres, (H*W, 3) float32; read-only, shared."""
    u, v = np.meshgrid(np.arange(width, dtype=np.float64) + 0.5, np.arange(height, dtype=np.float64) + 0.5)
    d = np.stack([(u - cx) / fx, (v - cy) / fy, np.ones_like(u)], -1).reshape(-1, 3)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    r = d.astype(np.float32)
    r.flags.writeable = False
    return r


@dataclass
class Background:
    """Renders the background (sky + optional ground) for a camera pose."""

    sky: SkyParams
    ground: GroundParams | None
    haze_bgr: np.ndarray
    visibility_m: float = 6000.0
    air_temp_c: float = 15.0

    def __post_init__(self) -> None:
        # Textures are generated on first use (a second or two), so building scenarios is cheap.
        self._pano_img: np.ndarray | None = None
        self._tex_levels: list[np.ndarray] | None = None

    @property
    def _pano(self) -> np.ndarray:
        if self._pano_img is None:
            self._pano_img = sky_panorama(self.sky)
        return self._pano_img

    @property
    def _tex(self) -> list[np.ndarray] | None:
        if self._tex_levels is None and self.ground is not None:
            self._tex_levels = ground_texture(self.ground)
        return self._tex_levels

    def rays(self, K: np.ndarray, width: int, height: int) -> np.ndarray:  # noqa: N803
        """Unit viewing rays of the pixel centres in the camera frame, (H*W, 3) float32, cached."""
        k = np.asarray(K, float)
        return pixel_rays(width, height, float(k[0, 0]), float(k[1, 1]), float(k[0, 2]), float(k[1, 2]))

    def render(self, cam: Camera, t: float) -> np.ndarray:
        """H x W x 4 uint8 background for the camera at time ``t``."""
        W, H = cam.width, cam.height  # noqa: N806
        rays = self.rays(cam.K, W, H).reshape(H, W, 3)
        d = cv2.transform(rays, cam.R_ned_from_cam.astype(np.float32))  # (H, W, 3) NED directions
        pano = self._pano
        ph, pw = pano.shape[:2]
        # Sky for every pixel (one coherent remap); the ground overwrites the rays that hit it.
        az = np.arctan2(d[..., 1], d[..., 0])
        el = np.arcsin(np.clip(d[..., 2], -1.0, 1.0))  # = -elevation (NED z is down)
        drift = self.sky.cloud_drift_rad_s * t * pw / (2 * math.pi) - 0.5
        mx = az * np.float32(pw / (2 * math.pi)) + np.float32(drift)
        my = el * np.float32(ph / math.pi) + np.float32(ph / 2 - 0.5)
        out = cv2.remap(pano, mx, my, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
        if self.ground is not None:
            gmask = d[..., 2] > 1e-4
            rows = np.flatnonzero(gmask.any(axis=1))
            if len(rows):
                r0, r1 = int(rows[0]), int(rows[-1]) + 1
                g = self._ground(d[r0:r1], cam)
                cv2.copyTo(g, gmask[r0:r1].astype(np.uint8), out[r0:r1])
        return out

    def sun_dir(self) -> np.ndarray:
        """Unit vector towards the sun (NED)."""
        a, e = self.sky.sun_az, self.sky.sun_el
        return np.array([math.cos(e) * math.cos(a), math.cos(e) * math.sin(a), -math.sin(e)])

    def add_glare(self, buf: np.ndarray, cam: Camera) -> None:
        """Veiling glare and lens-flare ghosts when the sun is in or near the view (colour channels only)."""
        s_cam = cam.R_ned_from_cam.T @ self.sun_dir()
        W, H = cam.width, cam.height  # noqa: N806
        half_diag = math.atan(math.hypot(W / 2 / cam.K[0, 0], H / 2 / cam.K[1, 1]))
        off_axis = math.acos(max(-1.0, min(1.0, float(s_cam[2]))))
        if off_axis > half_diag + 0.5:
            return
        # The glow is smooth: evaluate it on a 4x coarser grid and upsample.
        sub = self.rays(cam.K, W, H).reshape(H, W, 3)[1::4, 1::4]
        cosang = sub @ s_cam.astype(np.float32)
        ang = np.arccos(np.clip(cosang, -1.0, 1.0))
        g = cv2.resize(
            70.0 * np.exp(-ang / 0.12) + 25.0 * np.exp(-ang / 0.45), (W, H), interpolation=cv2.INTER_LINEAR
        )
        layer = np.zeros((H, W, 4), np.float32)
        layer[..., 0] = g * 0.85
        layer[..., 1] = g * 0.95
        layer[..., 2] = g
        if s_cam[2] > 0.05:
            # Ghosts along the line from the sun through the image centre.
            u = cam.K[0, 0] * s_cam[0] / s_cam[2] + cam.K[0, 2]
            v = cam.K[1, 1] * s_cam[1] / s_cam[2] + cam.K[1, 2]
            cx, cy = cam.K[0, 2], cam.K[1, 2]
            ghosts = np.zeros_like(layer)
            for k, (f, r, a) in enumerate(((-0.4, 0.05, 18.0), (-0.8, 0.09, 12.0), (-1.3, 0.04, 22.0))):
                px, py = cx + f * (u - cx), cy + f * (v - cy)
                col = (a * 0.6, a * 0.9, a * (1.0 if k != 1 else 0.6), 0.0)
                cv2.circle(
                    ghosts,
                    (int(round(px * 16)), int(round(py * 16))),
                    int(round(r * W * 16)),
                    col,
                    -1,
                    cv2.LINE_AA,
                    4,
                )
            layer += ghosts
        cv2.add(buf, layer.astype(np.uint8), dst=buf)

    def _ground(self, d: np.ndarray, cam: Camera) -> np.ndarray:
        """Ground colour + temperature for a block of NED rays (h, W, 3); rays not hitting it are junk."""
        levels = self._tex
        gp = self.ground
        h = max(0.05, -float(cam.C[2]))
        dz = np.maximum(d[..., 2], np.float32(1e-4))
        tdist = np.minimum(np.float32(h) / dz, np.float32(30000.0))
        size_m = np.float32(gp.size * gp.m_per_px)
        inv = np.float32(1.0 / gp.m_per_px)
        nn = np.float32(cam.C[0]) + tdist * d[..., 0]
        ee = np.float32(cam.C[1]) + tdist * d[..., 1]
        # Wrap into one tile (cheaper than np.mod) so float32 keeps sub-pixel precision far away.
        nn -= np.floor(nn / size_m) * size_m
        ee -= np.floor(ee / size_m) * size_m
        u = ee * inv - np.float32(0.5)
        v = nn * inv - np.float32(0.5)
        # Trilinear-style filtering: pick the pyramid level whose texels match the pixel footprint
        # (the larger, along-slope footprint), so far ground does not alias or shimmer.
        fpx = tdist / (np.float32(cam.K[0, 0]) * np.maximum(dz, np.float32(1e-3)))
        lev = np.clip(
            np.log2(np.maximum(fpx * (inv * np.float32(1.2)), np.float32(1e-6))) * np.float32(0.5),
            0,
            len(levels) - 1,
        )
        lo, hi = int(math.floor(float(lev.min()))), int(math.ceil(float(lev.max())))
        # Distance (and so the level) changes mostly from row to row: sample each level only on the
        # rows where it contributes.
        row_min, row_max = lev.min(axis=1), lev.max(axis=1)
        nrows = lev.shape[0]
        col = None
        for li in range(hi, lo - 1, -1):
            tex = levels[li]
            rows = (
                np.flatnonzero((row_max > li - 1) & (row_min < li + 1))
                if col is not None
                else np.arange(nrows)
            )
            if len(rows) == 0:
                continue
            r0, r1 = int(rows[0]), int(rows[-1]) + 1
            uu, vv = u[r0:r1], v[r0:r1]
            if li == 0:
                s_img = cv2.remap(tex, uu, vv, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP)
            else:
                fs = np.float32(tex.shape[0] / levels[0].shape[0])
                off = np.float32(0.5 * fs - 0.5)
                s_img = cv2.remap(
                    tex, uu * fs + off, vv * fs + off, cv2.INTER_LINEAR, borderMode=cv2.BORDER_WRAP
                )
            if col is None:
                col = s_img
            else:
                w = np.clip(lev[r0:r1] - np.float32(li), 0, 1)
                col[r0:r1] = cv2.blendLinear(s_img, col[r0:r1], np.float32(1.0) - w, w)
        fog = np.exp(-tdist * np.float32(1.0 / self.visibility_m))
        haze = np.empty_like(col)
        haze[...] = (*self.haze_bgr.tolist(), float(encode_temp(self.air_temp_c)))
        return cv2.blendLinear(col, haze, fog, np.float32(1.0) - fog)
