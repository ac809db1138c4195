"""Bird's-eye view (BEV) of the floor from the camera calibration (paper Sec. 3.1.1).

The homography comes from the pinhole intrinsics and the mount pose in
``CameraSpec``, not from hand-picked points. Frames (DESIGN.md):

- C1, the planar camera frame: origin on the floor under the optical centre,
  x forward along the ground projection of the optical axis, y left, metres.
- BEV: the rectified floor image, drawn forward-up and left-left. A BEV pixel is
  addressed as ``p_BEV = (row, col)`` (numpy index order). Both C1 axes run
  against the index axes, so the paper's Eq. 1 holds with a scalar scale:

      p_C1 = s * p_BEV + b,   s = -resolution_m,   b = (x_max_m, y_max_m)

  (row 0 is the far edge x_max, column 0 the left edge y_max). OpenCV point
  arrays are (x=col, y=row): flip them with ``[:, ::-1]`` before Eq. 1.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import cast

import cv2
import numpy as np
from numpy.typing import NDArray

from protocol.errors import TowFleetError
from protocol.geometry import FloatArray
from protocol.robot import CameraSpec

UInt8Image = NDArray[np.uint8]


class BevError(TowFleetError, ValueError):
    """A BEV grid the camera cannot fill (a corner outside the image, empty extent)."""


@dataclass(frozen=True, slots=True)
class BevGrid:
    """A metric grid on the floor in C1: pixel centres every ``resolution_m``."""

    resolution_m: float
    x_min_m: float
    x_max_m: float
    y_min_m: float
    y_max_m: float

    def __post_init__(self) -> None:
        if self.resolution_m <= 0:
            raise BevError(f"resolution_m must be positive, got {self.resolution_m}")
        if self.x_max_m - self.x_min_m < self.resolution_m:
            raise BevError(f"x extent {self.x_min_m}..{self.x_max_m} m is empty")
        if self.y_max_m - self.y_min_m < self.resolution_m:
            raise BevError(f"y extent {self.y_min_m}..{self.y_max_m} m is empty")

    @property
    def rows(self) -> int:
        return round((self.x_max_m - self.x_min_m) / self.resolution_m) + 1

    @property
    def cols(self) -> int:
        return round((self.y_max_m - self.y_min_m) / self.resolution_m) + 1

    @property
    def scale(self) -> float:
        """The paper's s in Eq. 1 (negative: indices grow backward and rightward)."""
        return -self.resolution_m

    @property
    def bias(self) -> FloatArray:
        """The paper's b in Eq. 1: C1 coordinates of pixel (0, 0)."""
        return np.array([self.x_max_m, self.y_max_m])

    def bev_to_c1(self, p_bev: FloatArray) -> FloatArray:
        """Eq. 1, ``p_C1 = s * p_BEV + b`` for an (N, 2) array of (row, col)."""
        return self.scale * np.asarray(p_bev, dtype=np.float64).reshape(-1, 2) + self.bias

    def c1_to_bev(self, p_c1: FloatArray) -> FloatArray:
        """Inverse of Eq. 1: (N, 2) C1 metres to fractional (row, col)."""
        return (np.asarray(p_c1, dtype=np.float64).reshape(-1, 2) - self.bias) / self.scale

    def bev_from_cv(self) -> FloatArray:
        """3x3 matrix taking OpenCV BEV points (col, row, 1) to C1 (x, y, 1)."""
        r = self.resolution_m
        return np.array([[0.0, -r, self.x_max_m], [-r, 0.0, self.y_max_m], [0.0, 0.0, 1.0]])


def camera_rotation(camera: CameraSpec) -> FloatArray:
    """Columns are the camera axes (x right, y down, z optical) expressed in C1."""
    s, c = math.sin(camera.pitch_down_rad), math.cos(camera.pitch_down_rad)
    return np.array(
        [
            [0.0, -s, c],
            [-1.0, 0.0, 0.0],
            [0.0, -c, -s],
        ]
    )


def intrinsics(camera: CameraSpec) -> FloatArray:
    return np.array(
        [
            [camera.fx_px, 0.0, camera.cx_px],
            [0.0, camera.fy_px, camera.cy_px],
            [0.0, 0.0, 1.0],
        ]
    )


def ground_to_image_homography(camera: CameraSpec) -> FloatArray:
    """H with (u, v, 1) ~ H (x, y, 1) for a floor point (x, y) in C1.

    A floor point P = (x, y, 0) seen from the optical centre t = (0, 0, h) is
    P_cam = R^T (P - t) = R^T [e1 e2 -h e3] (x, y, 1), and (u, v, 1) ~ K P_cam.
    """
    rot_t = camera_rotation(camera).T
    plane = np.array([[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, -camera.mount_z_m]])
    return intrinsics(camera) @ rot_t @ plane


def project_ground_points(camera: CameraSpec, p_c1: FloatArray) -> FloatArray:
    """Pixel (u, v) of each (N, 2) floor point in C1; NaN for points behind the camera."""
    pts = np.asarray(p_c1, dtype=np.float64).reshape(-1, 2)
    homog = np.column_stack([pts, np.ones(len(pts))]) @ ground_to_image_homography(camera).T
    with np.errstate(divide="ignore", invalid="ignore"):
        uv = homog[:, :2] / homog[:, 2:3]
    uv[homog[:, 2] <= 0] = np.nan
    return uv


def image_to_ground(camera: CameraSpec, uv: FloatArray) -> FloatArray:
    """Floor point in C1 of each (N, 2) pixel (u, v); NaN above the horizon."""
    pix = np.asarray(uv, dtype=np.float64).reshape(-1, 2)
    homog = (
        np.column_stack([pix, np.ones(len(pix))])
        @ np.linalg.inv(ground_to_image_homography(camera)).T
    )
    with np.errstate(divide="ignore", invalid="ignore"):
        xy = homog[:, :2] / homog[:, 2:3]
    # a ray above the horizon meets the floor behind the camera (x < 0)
    xy[xy[:, 0] <= 0] = np.nan
    return xy


def max_half_width_m(camera: CameraSpec, x_min_m: float, *, margin_px: float = 1.0) -> float:
    """Widest symmetric lateral extent visible on the BEV's near row.

    The floor footprint is a trapezoid widening with distance, so the near row
    limits a rectangle: |y| <= (x cos(pitch) + h sin(pitch)) (cx - margin) / fx.
    """
    depth = x_min_m * math.cos(camera.pitch_down_rad) + camera.mount_z_m * math.sin(
        camera.pitch_down_rad
    )
    return depth * (camera.cx_px - margin_px) / camera.fx_px


@dataclass(frozen=True, slots=True)
class BevTransform:
    """The perspective warp from the camera image to a BEV grid (Algorithm 1, step 1)."""

    camera: CameraSpec
    grid: BevGrid
    image_from_bev: FloatArray  # 3x3, OpenCV BEV (col, row, 1) -> image (u, v, 1)

    @classmethod
    def build(cls, camera: CameraSpec, grid: BevGrid, *, margin_px: float = 0.5) -> BevTransform:
        """Compose the homography; refuse grids that reach outside the image."""
        image_from_bev = ground_to_image_homography(camera) @ grid.bev_from_cv()
        corners_c1 = np.array(
            [
                [grid.x_min_m, grid.y_min_m],
                [grid.x_min_m, grid.y_max_m],
                [grid.x_max_m, grid.y_min_m],
                [grid.x_max_m, grid.y_max_m],
            ]
        )
        uv = project_ground_points(camera, corners_c1)
        lo, hi = -0.5 + margin_px, np.array([camera.width_px, camera.height_px]) - 0.5 - margin_px
        bad = ~np.all((uv >= lo) & (uv <= hi), axis=1)
        if np.any(bad):
            x, y = corners_c1[int(np.argmax(bad))]
            raise BevError(
                f"BEV corner ({x:.3f}, {y:.3f}) m projects to pixel {uv[int(np.argmax(bad))]} "
                f"outside the {camera.width_px}x{camera.height_px} image; shrink the BEV extent "
                f"(half width at x={grid.x_min_m} m is at most "
                f"{max_half_width_m(camera, grid.x_min_m):.3f} m)"
            )
        return cls(camera, grid, image_from_bev)

    def warp(self, image_bgr: UInt8Image) -> UInt8Image:
        """The BEV image, ``rows x cols x 3`` uint8, bilinear (cv2.warpPerspective)."""
        if image_bgr.shape[:2] != (self.camera.height_px, self.camera.width_px):
            raise BevError(
                f"image is {image_bgr.shape[1]}x{image_bgr.shape[0]}, the camera calibration "
                f"is {self.camera.width_px}x{self.camera.height_px}"
            )
        warped = cv2.warpPerspective(
            image_bgr,
            self.image_from_bev,
            (self.grid.cols, self.grid.rows),
            flags=cv2.INTER_LINEAR | cv2.WARP_INVERSE_MAP,
            borderMode=cv2.BORDER_REPLICATE,
        )
        return cast(UInt8Image, warped)
