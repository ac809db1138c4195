"""The bare floor: vinyl tiles with per-tile brightness jitter, mottle, grout and stains;
optionally a checkerboard of two tile colours and the flecks of speckled vinyl.

Raster convention (shared with ``sim.floor``): pixel (col, row) has its centre
at x = (col + 0.5) m_per_px, y = size_y - (row + 0.5) m_per_px, so row 0 is the
floor's y = max edge and the image reads like a plan with +y up. Colours are
BGR, OpenCV's order. Everything is drawn with whole-array numpy/OpenCV calls;
only the rows and columns that carry grout are touched for the grout.
"""

from __future__ import annotations

import math

import cv2
import numpy as np
from numpy.typing import NDArray

from protocol.hospital_map import FloorSpec
from sim.render.arrays import u8

MOTTLE_CELL_M = 0.12  # [m] scale of the vinyl's cloudy mottle
MOTTLE_AMPLITUDE = 4.0  # [8-bit levels] standard deviation of the mottle
SPECKLE_LEVELS = 3  # [8-bit levels] half-range of the per-pixel speckle
STAIN_AXIS_M = (0.03, 0.30)  # [m] range of stain semi-axes (log-uniform)
SCUFF_FRACTION = 0.35  # share of "stains" that are dark wheel/heel scuffs instead


def bgr(rgb: tuple[int, int, int]) -> tuple[int, int, int]:
    return (rgb[2], rgb[1], rgb[0])


def tile_albedo(
    shape_px: tuple[int, int], m_per_px: float, floor: FloorSpec, rng: np.random.Generator
) -> NDArray[np.uint8]:
    """Tiles (every other one ``checker_rgb`` if set), mottle, speckle and grout as an
    H x W x 3 BGR image."""
    luma = _tile_luma(shape_px, m_per_px, floor, rng)
    checker = None if floor.checker_rgb is None else _tinted(luma.copy(), floor.checker_rgb)
    image = _tinted(luma, floor.tile_rgb)
    if checker is not None:
        odd = _odd_tiles(shape_px, m_per_px, floor.tile_size_m)
        image[odd] = checker[odd]
    _draw_grout(image, m_per_px, floor)
    return image


def _tinted(luma: NDArray[np.float32], rgb: tuple[int, int, int]) -> NDArray[np.uint8]:
    """``rgb`` plus the brightness offsets ``luma`` (clamped in place), as BGR."""
    levels = bgr(rgb)
    # clamp so luma + level >= 0 for every channel: convertScaleAbs is then a plain
    # saturating float -> uint8 conversion (and several times faster than cv2.add)
    np.maximum(luma, -float(min(levels)), out=luma)
    return u8(cv2.merge([cv2.convertScaleAbs(luma, alpha=1.0, beta=float(v)) for v in levels]))


def _tile_index(
    shape_px: tuple[int, int], m_per_px: float, tile_size_m: float
) -> tuple[NDArray, NDArray]:
    """(row, col) tile number of each raster row and column, rows counted from y = 0."""
    height, width = shape_px
    tile_px = tile_size_m / m_per_px
    cols_tile = (np.arange(width) + 0.5) // tile_px
    rows_tile = (height - np.arange(height) - 0.5) // tile_px
    return rows_tile.astype(np.intp), cols_tile.astype(np.intp)


def _odd_tiles(shape_px: tuple[int, int], m_per_px: float, tile_size_m: float) -> NDArray[np.bool_]:
    """H x W mask of the tiles whose row + column number is odd (the checker's dark ones)."""
    rows_tile, cols_tile = _tile_index(shape_px, m_per_px, tile_size_m)
    return ((rows_tile[:, None] + cols_tile[None, :]) % 2).astype(bool)


def _tile_luma(
    shape_px: tuple[int, int], m_per_px: float, floor: FloorSpec, rng: np.random.Generator
) -> NDArray[np.float32]:
    """Brightness offset per pixel: tile jitter + low-frequency mottle + speckle."""
    height, width = shape_px
    rows_tile, cols_tile = _tile_index(shape_px, m_per_px, floor.tile_size_m)
    n_rows, n_cols = int(rows_tile.max()) + 1, int(cols_tile.max()) + 1
    jitter = rng.uniform(-floor.tile_rgb_jitter, floor.tile_rgb_jitter, (n_rows, n_cols))
    luma = jitter.astype(np.float32)[rows_tile][:, cols_tile]
    cell_px = max(2.0, MOTTLE_CELL_M / m_per_px)
    coarse_shape = (math.ceil(height / cell_px) + 1, math.ceil(width / cell_px) + 1)
    coarse = rng.normal(0.0, MOTTLE_AMPLITUDE, coarse_shape).astype(np.float32)
    luma += cv2.resize(coarse, (width, height), interpolation=cv2.INTER_CUBIC)
    speckle = rng.integers(-SPECKLE_LEVELS, SPECKLE_LEVELS + 1, (height, width), dtype=np.int8)
    luma += speckle
    return luma


def grout_coverage(n_px: int, m_per_px: float, pitch_m: float, width_m: float) -> NDArray:
    """Fraction of each pixel (along one axis) covered by grout bands.

    Bands of ``width_m`` are centred on multiples of ``pitch_m``; pixel i spans
    [i, i + 1) * m_per_px. Exact 1-D box overlap, so sub-pixel grout stays honest.
    """
    cover = np.zeros(n_px)
    if width_m <= 0:
        return cover
    lo_px = np.arange(n_px) * m_per_px
    for k in range(round(n_px * m_per_px / pitch_m) + 1):
        a, b = k * pitch_m - width_m / 2, k * pitch_m + width_m / 2
        i0, i1 = max(0, int(a / m_per_px)), min(n_px, int(b / m_per_px) + 1)
        seg = lo_px[i0:i1]
        cover[i0:i1] += np.clip(np.minimum(seg + m_per_px, b) - np.maximum(seg, a), 0, None)
    return np.clip(cover / m_per_px, 0.0, 1.0)


def _draw_grout(image: NDArray[np.uint8], m_per_px: float, floor: FloorSpec) -> None:
    height, width = image.shape[:2]
    grout = np.array(bgr(floor.grout_rgb), np.float32)
    cov_x = grout_coverage(width, m_per_px, floor.tile_size_m, floor.grout_width_m)
    # rows count downward from y = max; the band positions are measured from y = 0
    cov_y = grout_coverage(height, m_per_px, floor.tile_size_m, floor.grout_width_m)[::-1]
    for col in np.nonzero(cov_x)[0]:
        a = np.float32(cov_x[col])
        image[:, col] = (image[:, col] * (1 - a) + grout * a).astype(np.uint8)
    for row in np.nonzero(cov_y)[0]:
        a = np.float32(cov_y[row])
        image[row] = (image[row] * (1 - a) + grout * a).astype(np.uint8)


def draw_flecks(
    image: NDArray[np.uint8], m_per_px: float, floor: FloorSpec, rng: np.random.Generator
) -> int:
    """Speckled vinyl: ``floor.flecks`` round flecks, Poisson in number; returns how many.

    A fleck of diameter d covers pi d^2 / 4 of the floor; one narrower than two pixels
    is blended into the pixel under its centre by that share, a larger one fills the
    pixels of its disk.
    """
    spec = floor.flecks
    if spec is None:
        return 0
    height, width = image.shape[:2]
    count = int(rng.poisson(spec.density_per_m2 * height * width * m_per_px**2))
    rows = rng.integers(0, height, count)
    cols = rng.integers(0, width, count)
    colours = np.array([bgr(c) for c in spec.rgb], np.float32)[
        rng.integers(0, len(spec.rgb), count)
    ]
    d_px = spec.size_m / m_per_px
    if d_px < 2.0:
        share = np.float32(min(1.0, math.pi * d_px**2 / 4))
        under = image[rows, cols].astype(np.float32)
        image[rows, cols] = np.clip(under + share * (colours - under), 0, 255).astype(np.uint8)
        return count
    r = d_px / 2
    offsets = [
        (dy, dx)
        for dy in range(-math.ceil(r), math.ceil(r) + 1)
        for dx in range(-math.ceil(r), math.ceil(r) + 1)
        if dx * dx + dy * dy <= r * r
    ]
    for dy, dx in offsets:
        image[np.clip(rows + dy, 0, height - 1), np.clip(cols + dx, 0, width - 1)] = colours
    return count


def draw_stains(
    image: NDArray[np.uint8], m_per_px: float, floor: FloorSpec, rng: np.random.Generator
) -> int:
    """Soft-edged stains and thin dark scuffs, Poisson in number; returns how many."""
    height, width = image.shape[:2]
    area_m2 = height * width * m_per_px**2
    count = int(rng.poisson(floor.stain_density_per_m2 * area_m2))
    for _ in range(count):
        centre = rng.uniform([0, 0], [width, height])
        if rng.random() < SCUFF_FRACTION:
            _draw_scuff(image, centre, m_per_px, rng)
        else:
            _draw_stain(image, centre, m_per_px, rng)
    return count


def _draw_stain(
    image: NDArray[np.uint8], centre: NDArray, m_per_px: float, rng: np.random.Generator
) -> None:
    lo, hi = np.log(STAIN_AXIS_M)
    axes_px = np.exp(rng.uniform(lo, hi, 2)) / m_per_px
    angle = float(rng.uniform(0, 180))
    soft_px = max(1.0, 0.3 * float(axes_px.min()))
    # brownish-yellow discolouration: blue drops most (multiplicative, BGR)
    tint = np.array([0.80, 0.88, 0.93], np.float32) ** rng.uniform(0.4, 1.2)
    _blend_soft(image, centre, axes_px, angle, soft_px, tint, thickness=-1)


def _draw_scuff(
    image: NDArray[np.uint8], centre: NDArray, m_per_px: float, rng: np.random.Generator
) -> None:
    length_px = rng.uniform(0.1, 0.5) / m_per_px
    axes_px = np.array([length_px, length_px * rng.uniform(0.2, 1.0)])
    angle = float(rng.uniform(0, 180))
    tint = np.full(3, rng.uniform(0.55, 0.8), np.float32)
    _blend_soft(image, centre, axes_px, angle, 0.7, tint, thickness=1, arc_deg=rng.uniform(20, 90))


def _blend_soft(
    image: NDArray[np.uint8],
    centre: NDArray,
    axes_px: NDArray,
    angle_deg: float,
    soft_px: float,
    tint: NDArray[np.float32],
    *,
    thickness: int,
    arc_deg: float = 360.0,
) -> None:
    """Multiply an ellipse (or arc) region by ``tint`` with a Gaussian-soft edge."""
    height, width = image.shape[:2]
    reach = int(axes_px.max() + 3 * soft_px) + 2
    x0, y0 = max(0, int(centre[0]) - reach), max(0, int(centre[1]) - reach)
    x1, y1 = min(width, int(centre[0]) + reach), min(height, int(centre[1]) + reach)
    if x1 <= x0 or y1 <= y0:
        return
    mask = np.zeros((y1 - y0, x1 - x0), np.float32)
    c = (round(centre[0] - x0), round(centre[1] - y0))
    axes = (max(1, round(axes_px[0])), max(1, round(axes_px[1])))
    cv2.ellipse(mask, c, axes, angle_deg, 0, arc_deg, 1.0, thickness, cv2.LINE_AA)
    mask = cv2.GaussianBlur(mask, (0, 0), soft_px)
    roi = image[y0:y1, x0:x1].astype(np.float32)
    factor = 1.0 - mask[:, :, None] * (1.0 - tint)
    image[y0:y1, x0:x1] = np.clip(roi * factor, 0, 255).astype(np.uint8)
