"""Things laid on the floor: lane tape, wall baseboards and ArUco fiducials.

Tape and walls are bands of an exact width around a polyline, mitred at sharp
corners. OpenCV's LINE_AA fill widens a band by about a pixel and ignores
sub-pixel offsets, so coverage is computed by supersampling instead: the band
is cut into short chunks, each chunk's polygon is filled without antialiasing
at ``SUPERSAMPLE`` x resolution in a small window and box-averaged
(INTER_AREA) back to raster pixels. Adjacent chunks share their cut edge, so
their coverages add up (within a sub-sample at the seam). The width is right
to about 0.05 px; ``tests/sim/test_floor.py`` measures it.
"""

from __future__ import annotations

import itertools
import math

import cv2
import numpy as np
from numpy.typing import NDArray

from protocol.hospital_map import Fiducial, Lane
from sim.render.arrays import u8

SUPERSAMPLE = 4  # sub-samples per raster pixel along each axis
CHUNK_PX = 96.0  # [raster px] band length filled per supersampled window
MITRE_LIMIT = 4.0  # longest mitre, in half-widths, before the corner is bevelled
POLY_SHIFT = 4  # fractional bits of fillPoly coordinates
TAPE_GRAIN = 0.03  # relative per-pixel brightness spread of the tape
TAPE_WEAR_CELL_PX = 5.0  # [px] scale of worn patches
QUIET_MODULES = 1  # white border around a fiducial, in marker modules
BASEBOARD_BGR = (46, 50, 56)  # dark grey-brown rubber baseboard


def densify(points: NDArray, step: float) -> NDArray:
    """Insert points so consecutive ones are at most ``step`` apart (same units)."""
    seg = np.diff(points, axis=0)
    n = np.maximum(1, np.ceil(np.linalg.norm(seg, axis=1) / step)).astype(np.intp)
    if np.all(n == 1):
        return points
    start = np.repeat(points[:-1], n, axis=0)
    first = np.repeat(np.cumsum(n) - n, n)
    t = (np.arange(int(n.sum())) - first + 1) / np.repeat(n, n)
    return np.vstack([points[:1], start + t[:, None] * np.repeat(seg, n, axis=0)])


def _dedupe(points: NDArray, eps: float = 1e-6) -> NDArray:
    """Drop vertices that repeat the previous one (fillets can emit such pairs)."""
    keep = np.ones(len(points), bool)
    keep[1:] = np.linalg.norm(np.diff(points, axis=0), axis=1) > eps
    return points[keep]


def mitre_offsets(points: NDArray) -> NDArray:
    """Unit-half-width offset of each vertex to the left of the travel direction.

    At an interior vertex with segment normals n1, n2 the mitre vector is
    (n1 + n2) / (1 + n1 . n2): it lands on both offset lines, |m| = 1 / cos(turn/2).
    Ends use their segment's normal, so the tape is cut square.
    """
    d = np.diff(points, axis=0)
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    normals = np.column_stack([-d[:, 1], d[:, 0]])
    n_in = np.vstack([normals[:1], normals])
    n_out = np.vstack([normals, normals[-1:]])
    denom = 1.0 + (n_in * n_out).sum(axis=1, keepdims=True)
    mitre = (n_in + n_out) / np.maximum(denom, 2.0 / MITRE_LIMIT**2)
    return mitre


def band_coverage(
    shape_px: tuple[int, int], centre_px: NDArray, width_px: float
) -> tuple[NDArray[np.uint8], tuple[int, int]]:
    """Coverage (0..255) of a band around ``centre_px`` (N x 2, col/row) in its bbox.

    Returns the mask and the bbox origin (col0, row0) in the raster.
    """
    pts = densify(_dedupe(np.asarray(centre_px, np.float64)), CHUNK_PX / 8)
    # fillPoly without AA takes every sub-sample whose centre is within half a
    # sub-sample of the polygon, i.e. it dilates by 1/2 sub-sample: pre-shrink
    half = max(width_px / 2.0 - 0.5 / SUPERSAMPLE, 0.25 / SUPERSAMPLE)
    offsets = mitre_offsets(pts) * half
    left, right = pts + offsets, pts - offsets
    reach = half * MITRE_LIMIT + 2
    lo = np.maximum(np.floor(pts.min(axis=0) - reach), 0).astype(int)
    hi = np.minimum(np.ceil(pts.max(axis=0) + reach), [shape_px[1], shape_px[0]]).astype(int)
    mask = np.zeros((max(0, hi[1] - lo[1]), max(0, hi[0] - lo[0])), np.uint8)
    if mask.size == 0:
        return mask, (int(lo[0]), int(lo[1]))
    seg = np.linalg.norm(np.diff(pts, axis=0), axis=1)
    breaks = np.searchsorted(np.cumsum(seg), np.arange(CHUNK_PX, seg.sum(), CHUNK_PX))
    bounds = [0, *sorted({int(b) + 1 for b in breaks}), len(pts) - 1]
    for i0, i1 in itertools.pairwise(bounds):
        if i1 > i0:
            quad = np.vstack([left[i0 : i1 + 1], right[i0 : i1 + 1][::-1]])
            _add_polygon_coverage(mask, quad - lo)
    return mask, (int(lo[0]), int(lo[1]))


def _add_polygon_coverage(mask: NDArray[np.uint8], poly_px: NDArray) -> None:
    """Add one polygon's exact-ish pixel coverage into ``mask`` (saturating)."""
    h, w = mask.shape
    x0 = max(0, math.floor(poly_px[:, 0].min()))
    y0 = max(0, math.floor(poly_px[:, 1].min()))
    x1 = min(w, math.ceil(poly_px[:, 0].max()) + 1)
    y1 = min(h, math.ceil(poly_px[:, 1].max()) + 1)
    if x1 <= x0 or y1 <= y0:
        return
    s = SUPERSAMPLE
    fine = np.zeros(((y1 - y0) * s, (x1 - x0) * s), np.uint8)
    # raster pixel centre c covers [c - 0.5, c + 0.5); sub-sample k of it sits at
    # fine coordinate (c - origin + 0.5) * s - 0.5
    fine_xy = (poly_px - [x0, y0] + 0.5) * s - 0.5
    pts = np.round(fine_xy * (1 << POLY_SHIFT)).astype(np.int32)
    cv2.fillPoly(fine, [pts], 255, cv2.LINE_8, POLY_SHIFT)
    coarse = cv2.resize(fine, (x1 - x0, y1 - y0), interpolation=cv2.INTER_AREA)
    roi = mask[y0:y1, x0:x1]
    cv2.add(roi, coarse, dst=roi)


def composite_band(
    image: NDArray[np.uint8],
    mask: NDArray[np.uint8],
    origin: tuple[int, int],
    colour_bgr: NDArray[np.float32],
    *,
    alpha: NDArray[np.float32] | None = None,
    covered: tuple[NDArray[np.intp], NDArray[np.intp]] | None = None,
) -> None:
    """Blend ``colour_bgr`` (one colour, or one per covered pixel) where ``mask`` > 0.

    Only covered pixels are read and written; ``covered`` passes ``np.nonzero(mask)``
    when the caller already has it. ``alpha`` scales the coverage per covered
    pixel (tape wear).
    """
    rows, cols = np.nonzero(mask) if covered is None else covered
    a = mask[rows, cols].astype(np.float32) / 255.0
    if alpha is not None:
        a *= alpha
    rows_r, cols_r = rows + origin[1], cols + origin[0]
    under = image[rows_r, cols_r].astype(np.float32)
    image[rows_r, cols_r] = np.clip(under + (colour_bgr - under) * a[:, None], 0, 255)


def draw_lane(
    image: NDArray[np.uint8],
    lane: Lane,
    centre_px: NDArray,
    m_per_px: float,
    rng: np.random.Generator,
) -> None:
    """Tape of ``lane.width_m`` in ``lane.rgb`` with grain and worn patches."""
    mask, origin = band_coverage(image.shape[:2], centre_px, lane.width_m / m_per_px)
    rows, cols = np.nonzero(mask)
    wear = _value_noise(rows, cols, mask.shape, TAPE_WEAR_CELL_PX, rng)
    # worn patches (top ~10 % of the noise) let the floor show through a little
    alpha = 1.0 - 0.45 * np.clip((wear - 0.82) / 0.18, 0.0, 1.0)
    grain = 1.0 + rng.normal(0.0, TAPE_GRAIN, len(rows)).astype(np.float32)
    dirt = 1.0 - 0.08 * np.clip((0.25 - wear) / 0.25, 0.0, 1.0)
    colour = np.array(lane.rgb[::-1], np.float32)[None, :] * (grain * dirt)[:, None]
    composite_band(image, mask, origin, colour, alpha=alpha, covered=(rows, cols))


def draw_wall(
    image: NDArray[np.uint8], points_px: NDArray, thickness_px: float, rng: np.random.Generator
) -> None:
    """The wall's footprint as a dark baseboard band (mitred corners)."""
    mask, origin = band_coverage(image.shape[:2], points_px, thickness_px)
    rows, cols = np.nonzero(mask)
    shade = rng.normal(1.0, 0.04, len(rows)).astype(np.float32)
    colour = np.array(BASEBOARD_BGR, np.float32)[None, :] * shade[:, None]
    composite_band(image, mask, origin, colour, covered=(rows, cols))


def _value_noise(
    rows: NDArray[np.intp],
    cols: NDArray[np.intp],
    shape: tuple[int, ...],
    cell_px: float,
    rng: np.random.Generator,
) -> NDArray[np.float32]:
    """Smooth noise in [0, 1]: a random grid of ``cell_px`` bilinearly interpolated."""
    grid = rng.random((int(shape[0] / cell_px) + 2, int(shape[1] / cell_px) + 2))
    r, c = rows / cell_px, cols / cell_px
    r0, c0 = r.astype(np.intp), c.astype(np.intp)
    fr, fc = r - r0, c - c0
    top = grid[r0, c0] * (1 - fc) + grid[r0, c0 + 1] * fc
    bottom = grid[r0 + 1, c0] * (1 - fc) + grid[r0 + 1, c0 + 1] * fc
    return (top * (1 - fr) + bottom * fr).astype(np.float32)


def fiducial_patch(dictionary_name: str, marker_id: int) -> NDArray[np.uint8]:
    """The marker with its quiet border at 16 px per module, grey levels (0 black)."""
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary_name))
    modules = dictionary.markerSize + 2
    module_px = 16
    marker = cv2.aruco.generateImageMarker(dictionary, marker_id, modules * module_px)
    border = QUIET_MODULES * module_px
    return u8(cv2.copyMakeBorder(marker, *(border,) * 4, cv2.BORDER_CONSTANT, value=255))


def draw_fiducial(
    image: NDArray[np.uint8],
    fiducial: Fiducial,
    dictionary_name: str,
    world_to_px: NDArray,
    m_per_px: float,
) -> None:
    """Warp the marker onto the floor at its pose; ``size_m`` is the black square's side.

    The patch (with its quiet border, side S) is pre-shrunk with INTER_AREA to
    about twice the raster scale, then placed by one affine warp.
    """
    dictionary = cv2.aruco.getPredefinedDictionary(getattr(cv2.aruco, dictionary_name))
    modules = dictionary.markerSize + 2
    side_m = fiducial.size_m * (modules + 2 * QUIET_MODULES) / modules
    n_px = max(4, round(side_m / m_per_px * 2))
    patch = fiducial_patch(dictionary_name, fiducial.id)
    patch = u8(cv2.resize(patch, (n_px, n_px), interpolation=cv2.INTER_AREA))
    _blend_affine(image, patch, _patch_affine(fiducial, side_m, n_px, world_to_px))


def _patch_affine(fiducial: Fiducial, side_m: float, n_px: int, world_to_px: NDArray) -> NDArray:
    """2x3 affine from patch pixels (a, b) to raster pixels.

    Patch column a runs along the marker's +x = e_x = (cos yaw, sin yaw), row b
    along -e_y (rows go down the printed marker), pixel centres at (k + 1/2) S / n
    from the patch corner: p(a, b) = c + (a + 1/2 - n/2) d e_x - (b + 1/2 - n/2) d e_y
    with d = S / n; then the raster's own affine S_px (``world_to_px``).
    """
    c, s = math.cos(fiducial.yaw_rad), math.sin(fiducial.yaw_rad)
    step = side_m / n_px
    ex, ey = np.array([c, s]) * step, np.array([-s, c]) * step
    origin = np.array([fiducial.x, fiducial.y]) + (0.5 - n_px / 2) * (ex - ey)
    world = np.column_stack([ex, -ey, origin])
    return world_to_px[:2, :2] @ world + np.column_stack([np.zeros((2, 2)), world_to_px[:2, 2]])


def _blend_affine(image: NDArray[np.uint8], patch: NDArray[np.uint8], affine: NDArray) -> None:
    """Composite a grey patch into ``image`` through ``affine``, antialiased at its edge."""
    n = patch.shape[0]
    corners = cv2.transform(np.array([[[0, 0], [n, 0], [0, n], [n, n]]], np.float64), affine)[0]
    h, w = image.shape[:2]
    x0, y0 = np.maximum(np.floor(corners.min(axis=0)).astype(int) - 1, 0)
    x1, y1 = np.minimum(np.ceil(corners.max(axis=0)).astype(int) + 2, [w, h])
    if x1 <= x0 or y1 <= y0:
        return
    local = affine.copy()
    local[:, 2] -= [x0, y0]
    size = (int(x1 - x0), int(y1 - y0))
    # replicate the (white) quiet border outward so partly covered edge pixels
    # blend floor with white, not with black
    warped = cv2.warpAffine(
        patch, local, size, flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REPLICATE
    )
    cover = cv2.warpAffine(np.full_like(patch, 255), local, size, flags=cv2.INTER_LINEAR)
    a = cover.astype(np.float32)[:, :, None] / 255.0
    roi = image[y0:y1, x0:x1].astype(np.float32)
    blended = roi * (1 - a) + warped.astype(np.float32)[:, :, None] * a
    image[y0:y1, x0:x1] = blended.astype(np.uint8)
