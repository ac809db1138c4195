"""What stands on the floor, drawn into the colour frame: prisms over their footprints.

A body (``sim.footprints.Footprint``) is drawn as the prism of its outline from
``z0_m`` to ``z1_m``: every face (bottom, top, sides) is a convex polygon, clipped to
the camera's near plane z_C >= ``NEAR_M`` in the optical frame and projected with
the intrinsics, p = K [R_RC^T (P_R - t)], then filled; the union of a convex prism's
faces is its silhouette. Bodies are drawn farthest first, so a nearer one hides a
farther one, and any body hides the floor and the tape under and behind it. The
colours are low in saturation (clothes, steel, bed linen), never a tape's hue.
"""

from __future__ import annotations

import math
import zlib
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from protocol.geometry import Pose2D
from sim.footprints import Footprint
from sim.render.ground import GroundGeometry

NEAR_M = 0.02  # [m] the near clipping plane in front of the optical centre
PIXEL_LIMIT = 30000  # [px] projected corners are clamped here (OpenCV's int coordinates)
BASE_BGR: dict[str, tuple[int, int, int]] = {
    "robot": (70, 66, 60),
    "chair": (40, 40, 44),
    "bed": (214, 218, 220),
    "cart": (150, 150, 146),
}
CLOTHES_BGR = ((60, 52, 48), (120, 110, 104), (40, 44, 70), (95, 100, 96), (170, 166, 160))


@dataclass(frozen=True, slots=True)
class SolidView:
    """A prism in G for the renderer (picklable: it travels in a camera capture)."""

    outline_xy: tuple[tuple[float, float], ...]
    z0_m: float
    z1_m: float
    bgr: tuple[int, int, int]


def solid_view(body: Footprint) -> SolidView:
    if body.kind == "person":
        bgr = CLOTHES_BGR[zlib.crc32(body.body_id.encode()) % len(CLOTHES_BGR)]
    else:
        bgr = BASE_BGR[body.kind]
    pts = tuple((float(x), float(y)) for x, y in body.outline())
    return SolidView(pts, body.z0_m, body.z1_m, bgr)


def _clip_near(poly: NDArray[np.float64]) -> NDArray[np.float64]:
    """Sutherland-Hodgman against z >= NEAR_M for one polygon in the optical frame."""
    out: list[NDArray[np.float64]] = []
    n = len(poly)
    for k in range(n):
        a, b = poly[k], poly[(k + 1) % n]
        a_in, b_in = a[2] >= NEAR_M, b[2] >= NEAR_M
        if a_in:
            out.append(a)
        if a_in != b_in:
            t = (NEAR_M - a[2]) / (b[2] - a[2])
            out.append(a + t * (b - a))
    return np.array(out).reshape(-1, 3)


def _faces(
    outline_c0: NDArray[np.float64], outline_c1: NDArray[np.float64]
) -> list[NDArray[np.float64]]:
    k = len(outline_c0)
    faces = [outline_c0, outline_c1]
    for i in range(k):
        j = (i + 1) % k
        faces.append(np.array([outline_c0[i], outline_c0[j], outline_c1[j], outline_c1[i]]))
    return faces


def draw_solids(
    frame: NDArray[np.uint8],
    geometry: GroundGeometry,
    robot_pose: Pose2D,
    solids: Sequence[SolidView],
) -> None:
    """Fill every solid's silhouette into ``frame`` (in place), farthest first."""
    if not solids:
        return
    import cv2  # the renderer's dependency, kept out of the simulator's import

    inv = robot_pose.inverse()
    drawn: list[tuple[float, list[NDArray[np.int32]], tuple[int, int, int]]] = []
    for solid in solids:
        xy_r = inv.apply(np.array(solid.outline_xy, dtype=np.float64))
        polys = []
        for z in (solid.z0_m, solid.z1_m):
            p_r = np.column_stack([xy_r, np.full(len(xy_r), z)]) - geometry.t_r
            polys.append(p_r @ geometry.r_rc)  # rows: R_RC^T (p - t), the optical frame
        if max(polys[0][:, 2].max(), polys[1][:, 2].max()) < NEAR_M:
            continue  # wholly behind the camera
        faces: list[NDArray[np.int32]] = []
        for face in _faces(polys[0], polys[1]):
            clipped = _clip_near(face)
            if len(clipped) < 3:
                continue
            hom = clipped @ geometry.k.T
            uv = np.clip(np.rint(hom[:, :2] / hom[:, 2:3]), -PIXEL_LIMIT, PIXEL_LIMIT)
            faces.append(uv.astype(np.int32))
        if faces:
            centre = xy_r.mean(axis=0)
            drawn.append((math.hypot(float(centre[0]), float(centre[1])), faces, solid.bgr))
    for _, silhouette, bgr in sorted(drawn, key=lambda d: -d[0]):
        for polygon in silhouette:
            cv2.fillConvexPoly(frame, polygon, bgr)
