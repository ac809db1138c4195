"""Per-frame camera disturbances: motion blur, exposure/WB drift, noise (glare: ``glare``).

Each is cheap enough for a 3 ms frame budget: blur is one small box or
``filter2D`` per image band and only where it changes the band, the gains are
applied by ``floor_warp`` to the raster window in view, and noise is a window
of a precomputed noise image at a seeded offset.
All are pure functions of (seed, t_s, pose, twist), so frames are reproducible.
"""

from __future__ import annotations

import hashlib
import math
import struct
from dataclasses import dataclass
from functools import lru_cache

import cv2
import numpy as np
from numpy.typing import NDArray

from protocol.geometry import Pose2D
from sim.lighting import LightingParams
from sim.render.arrays import u8
from sim.render.ground import GroundGeometry
from sim.render.seeding import SEED_MODULUS, rng_for

AXIS_TOLERANCE_PX = 2.5  # [px] streaks this thin along one image axis use a box filter
FILTER2D_DFT_AREA = 130  # kernel area at which cv2.filter2D (8-bit) switches to a DFT
BLUR_BANDS = 4  # image row bands with their own blur kernel (blur grows toward the bottom)
NOISE_PAD_PX = 32  # noise windows are picked from a (H + 2 pad) x (W + 2 pad) image
DRIFT_TERMS = 3  # sinusoids per drifting channel
DRIFT_PERIOD_S = (8.0, 120.0)  # [s] range of drift periods


def frame_key(seed: int, t_s: float, pose: Pose2D, twist: tuple[float, float, float]) -> int:
    """A 64-bit digest of everything a frame depends on (picks its noise window)."""
    packed = struct.pack("<Q7d", seed % SEED_MODULUS, t_s, pose.x_m, pose.y_m, pose.yaw_rad, *twist)
    return int.from_bytes(hashlib.blake2b(packed, digest_size=8).digest(), "little")


@dataclass(frozen=True)
class BlurBands:
    """The row bands of ``blur_vectors`` and the floor point (in R) seen at each band's
    centre pixel: fixed by the camera, so a renderer computes them once."""

    edges: tuple[int, ...]  # BLUR_BANDS + 1 row edges
    centres_r: NDArray[np.float64]  # (BLUR_BANDS, 2)
    r_to_px: tuple[tuple[float, float, float], ...]  # GroundGeometry.r_to_pixels, as floats

    @classmethod
    def of(cls, geometry: GroundGeometry) -> BlurBands:
        h, w = geometry.height_px, geometry.width_px
        edges = np.linspace(0, h, BLUR_BANDS + 1).round().astype(int)
        centres = np.column_stack(
            [np.full(BLUR_BANDS, (w - 1) / 2), (edges[:-1] + edges[1:] - 1) / 2]
        )
        r_to_px = tuple((float(a), float(b), float(c)) for a, b, c in geometry.r_to_pixels())
        return cls(tuple(int(e) for e in edges), geometry.pixels_to_ground(centres), r_to_px)


def blur_vectors(
    geometry: GroundGeometry,
    twist_r: tuple[float, float, float],
    exposure_s: float,
    *,
    bands: BlurBands | None = None,
) -> list[tuple[int, int, float, float]]:
    """Per row band (row0, row1, du, dv): image motion during the exposure.

    A floor point p (in R) moves relative to the robot at
    p_dot = -(v + omega x p) = (-v_x + w_z p_y, -v_y - w_z p_x); the streak is the
    image of p -/+ p_dot T/2 at the band's centre pixel. ``bands``: the camera's
    precomputed ``BlurBands`` (computed here if not given).
    """
    vx, vy, wz = twist_r
    if vx == 0.0 and vy == 0.0 and wz == 0.0:
        edges = bands.edges if bands is not None else BlurBands.of(geometry).edges
        return [(edges[i], edges[i + 1], 0.0, 0.0) for i in range(BLUR_BANDS)]
    b = bands if bands is not None else BlurBands.of(geometry)
    out = []
    # eight points: plain floats beat numpy's per-call overhead here
    for i, (px, py) in enumerate(b.centres_r.tolist()):
        hx, hy = (-vx + wz * py) * (exposure_s / 2), (-vy - wz * px) * (exposure_s / 2)
        u1, v1 = _pixel(b.r_to_px, px + hx, py + hy)
        u0, v0 = _pixel(b.r_to_px, px - hx, py - hy)
        out.append((b.edges[i], b.edges[i + 1], u1 - u0, v1 - v0))
    return out


def _pixel(p: tuple[tuple[float, float, float], ...], x: float, y: float) -> tuple[float, float]:
    """Floor point (x, y) in R -> pixel (u, v) through P; NaN behind the camera."""
    (a, b, c), (d, e, f), (g, h, i) = p
    w = g * x + h * y + i
    if w <= 1e-9:
        return math.nan, math.nan
    return (a * x + b * y + c) / w, (d * x + e * y + f) / w


@lru_cache(maxsize=256)
def line_kernel(du_q: float, dv_q: float) -> NDArray[np.float32]:
    """A normalised streak kernel from -d/2 to +d/2, one tap per pixel of its major axis.

    Tap k sits at k along the major axis and round(k minor / major) across it;
    its weight is the overlap of [k - 1/2, k + 1/2] with the box [-L/2, L/2],
    L = |major|, so the streak has its exact length. Point-symmetric, so the
    anchor is the centre as filter2D expects, with about half the taps of an
    antialiased line (filter2D's cost is per tap).
    """
    vertical = abs(dv_q) >= abs(du_q)
    major, minor = (dv_q, du_q) if vertical else (du_q, dv_q)
    half = abs(major) / 2
    h = max(1, math.ceil(half - 0.5))
    k = np.arange(-h, h + 1)
    weight = np.clip(np.minimum(k + 0.5, half) - np.maximum(k - 0.5, -half), 0.0, 1.0)
    across = np.round(k * (minor / abs(major))).astype(int) * int(np.sign(major))
    r = int(np.abs(across).max())
    kernel = np.zeros((2 * h + 1, 2 * r + 1) if vertical else (2 * r + 1, 2 * h + 1), np.float32)
    if vertical:
        kernel[k + h, across + r] = weight
    else:
        kernel[across + r, k + h] = weight
    return kernel / kernel.sum()


def motion_blur(
    image: NDArray[np.uint8], bands: list[tuple[int, int, float, float]]
) -> NDArray[np.uint8]:
    """Blur each band whose streak changes it (``_blurs``); if none does, return ``image``.

    A streak whose shorter image-axis extent is at most ``AXIS_TOLERANCE_PX`` is
    a separable box (``cv2.blur``, cost independent of length): at that width a
    box and a line look alike. Any other direction is a ``filter2D`` with the
    line kernel; a long one runs at 1/2 (or 1/4) resolution so its kernel stays
    under ``FILTER2D_DFT_AREA`` taps of bounding box, where OpenCV switches to a
    DFT that costs ten times more. The floor raster's detail is coarser than
    two image pixels, so the round trip loses nothing a streak that long keeps.
    """
    if not any(_blurs(du, dv) for _, _, du, dv in bands):
        return image
    out = np.empty_like(image)  # every row is written below: no copy of the whole frame
    h = image.shape[0]
    for r0, r1, du, dv in bands:
        if not _blurs(du, dv):
            out[r0:r1] = image[r0:r1]
            continue
        margin = math.ceil(max(abs(du), abs(dv)) / 2) + 2
        a, b = max(0, r0 - margin), min(h, r1 + margin)
        out[r0:r1] = _blur_band(image[a:b], du, dv)[r0 - a : r0 - a + (r1 - r0)]
    return out


def _blurs(du: float, dv: float) -> bool:
    """Whether the streak (du, dv) changes the band: at least 1 px long and not a
    1 x 1 box (a near-axis streak under 2 px along both axes rounds to one)."""
    if math.hypot(du, dv) < 1.0:
        return False
    return min(abs(du), abs(dv)) > AXIS_TOLERANCE_PX or _box_size(du, dv) != (1, 1)


def _blur_band(band: NDArray[np.uint8], du: float, dv: float) -> NDArray[np.uint8]:
    if min(abs(du), abs(dv)) <= AXIS_TOLERANCE_PX:
        return u8(cv2.blur(band, _box_size(du, dv), borderType=cv2.BORDER_REPLICATE))
    scale = 1
    while line_kernel(_half_px(du / scale), _half_px(dv / scale)).size >= FILTER2D_DFT_AREA:
        scale *= 2
    kernel = line_kernel(_half_px(du / scale), _half_px(dv / scale))
    if scale == 1:
        return u8(cv2.filter2D(band, -1, kernel, borderType=cv2.BORDER_REPLICATE))
    h, w = band.shape[:2]
    small = cv2.resize(band, (w // scale, max(1, h // scale)), interpolation=cv2.INTER_AREA)
    small = cv2.filter2D(small, -1, kernel, borderType=cv2.BORDER_REPLICATE)
    return u8(cv2.resize(small, (w, h), interpolation=cv2.INTER_LINEAR))


def _half_px(length_px: float) -> float:
    """Streak components quantised to 1/2 px, so kernels repeat (and stay cached)."""
    return round(length_px * 2) / 2


def _box_size(du: float, dv: float) -> tuple[int, int]:
    """(width, height) of the box for a near-axis streak (du, dv).

    A mostly vertical streak (the common case: driving forward) gets a box at
    least 3 px wide: OpenCV's box filter has a fast path for widths 3 and 5 that
    is ~3x faster than width 1, and +-1 px across the streak is within the
    axis tolerance and invisible on the floor raster's soft detail.
    """
    width, height = _odd(abs(du)), _odd(abs(dv))
    if height > width:
        width = max(width, 3)
    return (width, height)


def _odd(length_px: float) -> int:
    """The odd box length nearest ``length_px`` (odd keeps the box centred)."""
    return 2 * round((length_px - 1) / 2) + 1 if length_px > 1 else 1


class NoiseBank:
    """Zero-mean Gaussian sensor noise, one image cut into windows by a frame key.

    Stored as its positive and negative parts (uint8) so a frame pays two
    saturating adds; (2 pad + 1)^2 windows make repeats rare and unstructured.
    """

    def __init__(self, shape_hw: tuple[int, int], sigma: float, seed: int) -> None:
        h, w = shape_hw[0] + 2 * NOISE_PAD_PX, shape_hw[1] + 2 * NOISE_PAD_PX
        noise = rng_for(seed, 20).normal(0.0, sigma, (h, w, 3))
        noise = np.clip(np.round(noise), -255, 255)
        self._pos = np.maximum(noise, 0).astype(np.uint8)
        self._neg = np.maximum(-noise, 0).astype(np.uint8)
        self._shape = shape_hw
        self.sigma = sigma

    def apply(self, image: NDArray[np.uint8], key: int) -> None:
        if self.sigma <= 0:
            return
        span = 2 * NOISE_PAD_PX + 1
        dy, dx = key % span, (key // span) % span
        h, w = self._shape
        cv2.add(image, self._pos[dy : dy + h, dx : dx + w], dst=image)
        cv2.subtract(image, self._neg[dy : dy + h, dx : dx + w], dst=image)


@dataclass(frozen=True)
class ColourDrift:
    """Exposure and white balance over time, per channel c in (B, G, R):

    g_c(t) = g0 wb_c exp(a_e s_0(t) + a_wb s_c(t)),  s_k(t) = sum_j sin(2 pi f_kj t + phi_kj) / sqrt(J/2)

    (unit RMS; periods log-uniform in ``DRIFT_PERIOD_S``, phases seeded).
    """

    params: LightingParams
    freqs_hz: NDArray[np.float64]  # (4, J): exposure, then B, G, R
    phases_rad: NDArray[np.float64]

    @classmethod
    def seeded(cls, params: LightingParams, seed: int) -> ColourDrift:
        rng = rng_for(seed, 30)
        lo, hi = np.log(DRIFT_PERIOD_S)
        periods = np.exp(rng.uniform(lo, hi, (4, DRIFT_TERMS)))
        return cls(params, 1.0 / periods, rng.uniform(0, 2 * math.pi, (4, DRIFT_TERMS)))

    def gains_bgr(self, t_s: float) -> NDArray[np.float64]:
        s = np.sin(2 * math.pi * self.freqs_hz * t_s + self.phases_rad).sum(axis=1)
        s /= math.sqrt(DRIFT_TERMS / 2)
        p = self.params
        log_gain = p.exposure_drift * s[0] + p.wb_drift * s[1:]
        return p.exposure_gain * np.array(p.wb_bgr) * np.exp(log_gain)
