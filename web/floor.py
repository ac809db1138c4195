"""The floor texture: a top view of the map with its tiles, areas, lane tapes and tags.

One image, drawn once per map with OpenCV and shown as a single textured plane,
is far cheaper for the browser than hundreds of line nodes, and the lanes keep
their true tape width. Pixel (row, col) covers the floor point
(x, y) = ((col + 0.5) / k, (row + 0.5) / k) with k the pixels per metre, which is
how ``web.glb.image_quad_glb`` lays the image on the floor's rectangle (texture
coordinate (0, 0), the first pixel's corner, at the floor's origin).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from protocol.hospital_map import Area, HospitalMap, Station

MAX_FLOOR_PX = 2048  # longest side of the texture; browsers handle 2k textures everywhere
MAX_PX_PER_M = 50.0  # [px/m] 2 cm pixels already resolve a 5 cm tape
SUBPIXEL_BITS = 4  # cv2 fixed-point shift for anti-aliased lines

AREA_TINT_RGB: dict[str, tuple[int, int, int]] = {
    "lobby": (250, 236, 200),
    "ward": (214, 234, 248),
    "radiology": (232, 218, 239),
    "cardiology": (250, 219, 216),
    "lab": (213, 245, 227),
    "depot": (229, 231, 233),
    "corridor": (245, 245, 240),
    "other": (240, 240, 240),
}
STATION_KIND_RGB: dict[str, tuple[int, int, int]] = {
    "pickup": (31, 111, 235),
    "destination": (46, 160, 67),
    "depot": (90, 90, 90),
    "charger": (210, 170, 20),
}


@dataclass(frozen=True)
class FloorImage:
    rgb: NDArray[np.uint8]  # H x W x 3, row index along +y, column along +x
    px_per_m: float
    size_m: tuple[float, float]


def floor_scale(size_m: tuple[float, float], *, max_px: int = MAX_FLOOR_PX) -> float:
    """Pixels per metre: as fine as ``MAX_PX_PER_M`` while the longest side fits ``max_px``."""
    return min(MAX_PX_PER_M, max_px / max(size_m))


def render_floor(hmap: HospitalMap, *, max_px: int = MAX_FLOOR_PX) -> FloorImage:
    """Draw the map seen from above, in sRGB."""
    size = hmap.floor.size_m
    k = floor_scale(size, max_px=max_px)
    width_px, height_px = max(1, round(size[0] * k)), max(1, round(size[1] * k))
    img = np.empty((height_px, width_px, 3), dtype=np.uint8)
    img[:] = hmap.floor.tile_rgb
    _draw_grout(img, hmap, k)
    for area in hmap.areas:
        _draw_area(img, area, k)
    for lane in hmap.lanes:
        thickness = max(2, round(lane.width_m * k))
        _polyline(img, lane.centreline, k, lane.rgb, thickness)
    for fid in hmap.fiducials:
        _draw_fiducial(img, fid.x, fid.y, fid.yaw_rad, fid.size_m, k)
    for station in hmap.stations:
        _draw_station(img, station, k)
    return FloorImage(rgb=img, px_per_m=k, size_m=size)


def _fixed(xy_m: NDArray[np.float64], k: float) -> NDArray[np.int32]:
    """Metres -> cv2's fixed-point pixel coordinates (shifted by ``SUBPIXEL_BITS``)."""
    return np.round(np.asarray(xy_m) * k * (1 << SUBPIXEL_BITS)).astype(np.int32)


def _polyline(
    img: NDArray[np.uint8],
    pts_m: NDArray[np.float64],
    k: float,
    rgb: tuple[int, int, int],
    thickness: int,
) -> None:
    pts = _fixed(pts_m, k).reshape(-1, 1, 2)
    cv2.polylines(img, [pts], False, rgb, thickness, cv2.LINE_AA, SUBPIXEL_BITS)


def _draw_grout(img: NDArray[np.uint8], hmap: HospitalMap, k: float) -> None:
    """Grout every tile, only when tiles are at least 6 px wide (else it is noise)."""
    tile_px = hmap.floor.tile_size_m * k
    if tile_px < 6:
        return
    h, w = img.shape[:2]
    grout = hmap.floor.grout_rgb
    for col in np.arange(tile_px, w, tile_px):
        img[:, round(col) - 1 : round(col)] = grout
    for row in np.arange(tile_px, h, tile_px):
        img[round(row) - 1 : round(row), :] = grout


def _draw_area(img: NDArray[np.uint8], area: Area, k: float) -> None:
    """Tint the area's polygon (55 % tint over the tiles) and outline it."""
    pts = _fixed(np.array(area.polygon), k).reshape(-1, 1, 2)
    mask = np.zeros(img.shape[:2], dtype=np.uint8)
    cv2.fillPoly(mask, [pts], 255, cv2.LINE_8, SUBPIXEL_BITS)
    tint = np.array(AREA_TINT_RGB.get(area.kind, AREA_TINT_RGB["other"]), dtype=np.float32)
    sel = mask > 0
    img[sel] = (0.45 * img[sel] + 0.55 * tint).astype(np.uint8)
    cv2.polylines(img, [pts], True, (150, 150, 150), 1, cv2.LINE_AA, SUBPIXEL_BITS)


def _draw_fiducial(
    img: NDArray[np.uint8], x: float, y: float, yaw_rad: float, size_m: float, k: float
) -> None:
    c, s = math.cos(yaw_rad), math.sin(yaw_rad)
    half = size_m / 2
    corners = np.array([[-half, -half], [half, -half], [half, half], [-half, half]])
    world = corners @ np.array([[c, s], [-s, c]]) + np.array([x, y])
    cv2.fillConvexPoly(img, _fixed(world, k), (25, 25, 25), cv2.LINE_AA, SUBPIXEL_BITS)


def _draw_station(img: NDArray[np.uint8], station: Station, k: float) -> None:
    """A stop bar across the lane at the docking pose, in the station kind's colour."""
    p = station.pose
    normal = np.array([-math.sin(p.yaw_rad), math.cos(p.yaw_rad)])
    centre = np.array([p.x, p.y])
    bar = np.vstack([centre - 0.3 * normal, centre + 0.3 * normal])
    rgb = STATION_KIND_RGB.get(station.kind, (0, 0, 0))
    _polyline(img, bar, k, rgb, max(2, round(0.06 * k)))
