"""Sensor models: thermal camera, the thesis's pseudo-IR, and optional image degradations."""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np


@dataclass(frozen=True)
class AttitudeErrors:
    """How the attitude the pipeline is handed differs from the one a frame was rendered with.

    The simulator's attitude is otherwise exact, which no autopilot link is: ``latency_s`` is an
    unmodelled offset between exposure and the attitude sample (capture and transport delays the
    time sync does not see), ``rate_hz`` holds the latest sample of a stream at that rate instead of
    interpolating (0: continuous), ``noise_deg`` is white noise (1 sigma) on each of roll, pitch and
    yaw per sample. All 0: the exact attitude.
    """

    latency_s: float = 0.0
    rate_hz: float = 0.0
    noise_deg: float = 0.0

    def __post_init__(self) -> None:
        """Raise ``ValueError`` naming the field for a negative or non-finite value."""
        for name in ("latency_s", "rate_hz", "noise_deg"):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"attitude error {name} must be a finite number >= 0, got {v}")

    @property
    def exact(self) -> bool:
        """True when the reported attitude is the rendered one."""
        return self.latency_s == 0 and self.rate_hz == 0 and self.noise_deg == 0


@dataclass(frozen=True)
class Degradations:
    """Optional image degradations (all off by default except a little sensor noise).

    ``motion_blur_s``: exposure time for camera-motion blur; ``noise_sigma``: Gaussian noise (grey
    levels); ``jpeg_quality``: 0 off, else JPEG re-encoding quality (blocking artefacts like an
    H.264 stream); ``exposure_amp``: relative amplitude of slow auto-exposure changes;
    ``rolling_shutter_s``: sensor read-out time top to bottom.
    """

    motion_blur_s: float = 0.0
    noise_sigma: float = 1.5
    jpeg_quality: int = 0
    exposure_amp: float = 0.0
    exposure_period_s: float = 9.0
    rolling_shutter_s: float = 0.0
    thermal_noise: float = 2.0
    thermal_blur: float = 0.7
    thermal_fpn: float = 3.0

    def validate(self) -> None:
        for name in (
            "motion_blur_s",
            "noise_sigma",
            "exposure_amp",
            "rolling_shutter_s",
            "thermal_noise",
            "thermal_blur",
            "thermal_fpn",
        ):
            v = getattr(self, name)
            if not (math.isfinite(v) and v >= 0):
                raise ValueError(f"degradation {name} must be a finite number >= 0, got {v}")
        if not 0 <= self.jpeg_quality <= 100:
            raise ValueError(f"degradation jpeg_quality must be in 0..100, got {self.jpeg_quality}")
        if self.exposure_period_s <= 0:
            raise ValueError("degradation exposure_period_s must be > 0")


def motion_blur(img: np.ndarray, dx: float, dy: float) -> np.ndarray:
    """Linear blur along the image displacement (dx, dy) px during the exposure."""
    length = math.hypot(dx, dy)
    if length < 0.75:
        return img
    k = int(math.ceil(length)) | 1
    kern = np.zeros((k, k), np.float32)
    c = k // 2
    cv2.line(
        kern,
        (int(round(c - dx / 2)), int(round(c - dy / 2))),
        (int(round(c + dx / 2)), int(round(c + dy / 2))),
        1.0,
        1,
        cv2.LINE_AA,
    )
    s = kern.sum()
    if s <= 0:
        return img
    return cv2.filter2D(img, -1, kern / s, borderType=cv2.BORDER_REPLICATE)


_NOISE_BANK: dict[tuple, np.ndarray] = {}


def _noise_bank(shape: tuple[int, ...], sigma: float) -> np.ndarray:
    """Four frames of Gaussian noise (int16) a little larger than ``shape``, made once per shape."""
    key = (*shape, sigma)
    bank = _NOISE_BANK.get(key)
    if bank is None:
        r = np.random.default_rng(12345)
        bank = np.round(
            r.standard_normal((4, shape[0] + 16, shape[1] + 16, *shape[2:]), dtype=np.float32) * sigma
        ).astype(np.int16)
        if len(_NOISE_BANK) > 48:
            _NOISE_BANK.clear()
        _NOISE_BANK[key] = bank
    return bank


def add_noise(img: np.ndarray, sigma: float, rng: np.random.Generator) -> np.ndarray:
    """Gaussian noise: a randomly shifted window of a precomputed noise bank (fast, deterministic)."""
    if sigma <= 0:
        return img
    sigma = max(0.25, round(sigma * 4) / 4)  # quantised so a few noise banks serve all samples
    bank = _noise_bank(img.shape, sigma)
    k, dy, dx = int(rng.integers(0, 4)), int(rng.integers(0, 16)), int(rng.integers(0, 16))
    n = bank[k, dy : dy + img.shape[0], dx : dx + img.shape[1]]
    out = img.astype(np.int16)
    out += n
    return np.clip(out, 0, 255).astype(np.uint8)


def jpeg(img: np.ndarray, quality: int) -> np.ndarray:
    if quality <= 0:
        return img
    ok, enc = cv2.imencode(".jpg", img, [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    return cv2.imdecode(enc, cv2.IMREAD_UNCHANGED) if ok else img


def exposure(img: np.ndarray, gain: float) -> np.ndarray:
    if abs(gain - 1.0) < 1e-3:
        return img
    return cv2.convertScaleAbs(img, alpha=gain)


def pseudo_ir(bgr: np.ndarray) -> np.ndarray:
    """The thesis's pseudo-IR: grey, Gaussian blur, normalise, equalise, invert (grey x3)."""
    g = cv2.cvtColor(bgr, cv2.COLOR_BGR2GRAY)
    g = cv2.GaussianBlur(g, (5, 5), 0)
    g = cv2.normalize(g, None, 0, 255, cv2.NORM_MINMAX)
    g = cv2.equalizeHist(g)
    g = cv2.bitwise_not(g)
    return cv2.cvtColor(g, cv2.COLOR_GRAY2BGR)


@dataclass
class ThermalSensor:
    """Microbolometer-like rendering of a temperature image: auto-gain, blur, noise, fixed pattern."""

    width: int
    height: int
    seed: int = 0
    noise: float = 2.0
    blur: float = 0.7
    fpn: float = 3.0

    def __post_init__(self) -> None:
        rng = np.random.default_rng(50_000 + self.seed)
        col = rng.normal(0, 0.35, (1, self.width)).astype(np.float32)
        pix = rng.normal(0, 0.35, (self.height, self.width)).astype(np.float32)
        self._fpn = (col + pix) * self.fpn
        self._gain_state: tuple[float, float] | None = None

    def render(self, temp_u8: np.ndarray, rng: np.random.Generator, smooth_agc: bool = True) -> np.ndarray:
        """Encoded temperature channel (H x W uint8) to a white-hot grey image (H x W x 3 uint8)."""
        t = temp_u8.astype(np.float32)
        if self.blur > 0:
            t = cv2.GaussianBlur(t, (0, 0), self.blur)
        lo, hi = np.percentile(t[::4, ::4], (1.0, 99.7))
        if smooth_agc and self._gain_state is not None:
            # Automatic gain control settles over a few frames instead of jumping every frame.
            lo = 0.8 * self._gain_state[0] + 0.2 * lo
            hi = 0.8 * self._gain_state[1] + 0.2 * hi
        self._gain_state = (float(lo), float(hi))
        span = max(float(hi - lo), 12.0)
        g = (t - lo) * (235.0 / span) + 10.0
        g = g + self._fpn
        g8 = add_noise(np.clip(g, 0, 255).astype(np.uint8), self.noise, rng)
        return cv2.cvtColor(g8, cv2.COLOR_GRAY2BGR)
