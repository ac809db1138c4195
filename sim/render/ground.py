"""Pinhole camera over a flat floor: the fixed image <-> ground homography.

Frames (DESIGN.md): robot frame R has x forward, y left, z up, origin on the
floor under the platform centre. The optical frame C uses OpenCV's convention
(x right, y down, z along the optical axis). A pixel (u, v) has the ray
``r_C = K^-1 [u, v, 1]^T``; in R it is ``r_R = R_RC r_C`` from the optical
centre ``t = (m_x, m_y, m_z)``. It meets the floor z = 0 at

    p = t + lambda r_R,   lambda = m_z / (-r_R,z),

which is projective in (u, v):  [X, Y, W]^T = A R_RC K^-1 [u, v, 1]^T with
A = [[m_z, 0, -t_x], [0, m_z, -t_y], [0, 0, -1]] and W = -r_R,z > 0 for rays
that look down. This is the inverse of the BEV warp of the paper (Sec. 2.3.1,
Eq. 2 reads BEV pixels back to C1 metres); here it is built from the
intrinsics and the mount, never from hand-picked points.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from protocol.robot import CameraSpec

FloatArray = NDArray[np.float64]


def camera_rotation(camera: CameraSpec) -> FloatArray:
    """``R_RC``: columns are the optical axes (x right, y down, z forward) in R.

    z_C = (cos p cos psi_m, cos p sin psi_m, -sin p) for pitch p below the
    horizon and mount yaw psi_m; x_C = (sin psi_m, -cos psi_m, 0); y_C = z_C x x_C.
    """
    p, yaw = camera.pitch_down_rad, camera.mount_yaw_rad
    z_c = np.array([math.cos(p) * math.cos(yaw), math.cos(p) * math.sin(yaw), -math.sin(p)])
    x_c = np.array([math.sin(yaw), -math.cos(yaw), 0.0])
    y_c = np.cross(z_c, x_c)
    return np.column_stack([x_c, y_c, z_c])


def intrinsics(camera: CameraSpec) -> FloatArray:
    """The 3x3 pinhole matrix K from ``fx_px, fy_px, cx_px, cy_px``."""
    return np.array(
        [
            [camera.fx_px, 0.0, camera.cx_px],
            [0.0, camera.fy_px, camera.cy_px],
            [0.0, 0.0, 1.0],
        ]
    )


@dataclass(frozen=True)
class GroundGeometry:
    """The fixed image <-> floor relation of one camera mount (see module docstring)."""

    width_px: int
    height_px: int
    k: FloatArray  # 3x3 intrinsics
    r_rc: FloatArray  # 3x3 optical axes in R
    t_r: FloatArray  # optical centre in R, metres
    img_to_r: FloatArray  # 3x3 homography: pixel (u, v, 1) -> floor point in R

    @classmethod
    def from_camera(cls, camera: CameraSpec) -> GroundGeometry:
        k = intrinsics(camera)
        r_rc = camera_rotation(camera)
        t = np.array([camera.mount_x_m, camera.mount_y_m, camera.mount_z_m])
        if t[2] <= 0:
            raise ValueError(f"camera mount_z_m must be above the floor, got {t[2]}")
        a = np.array([[t[2], 0.0, -t[0]], [0.0, t[2], -t[1]], [0.0, 0.0, -1.0]])
        geometry = cls(camera.width_px, camera.height_px, k, r_rc, t, a @ r_rc @ np.linalg.inv(k))
        lowest = geometry.corner_ray_drops().min()
        if lowest <= 1e-6:
            raise ValueError(
                "camera mount does not look down enough: the top image rows see above the "
                f"horizon (pitch_down_rad={camera.pitch_down_rad:.3f} must exceed half the "
                f"vertical field of view, {camera.vfov_rad / 2:.3f})"
            )
        return geometry

    def corner_ray_drops(self) -> FloatArray:
        """-r_R,z at the four outer pixel corners; all > 0 means every pixel sees floor.

        W is affine in (u, v), so its minimum over the image is at a corner.
        """
        w, h = self.width_px, self.height_px
        corners = np.array([[-0.5, -0.5, 1], [w - 0.5, -0.5, 1], [-0.5, h - 0.5, 1]])
        corners = np.vstack([corners, [w - 0.5, h - 0.5, 1]])
        rays = (self.r_rc @ np.linalg.inv(self.k) @ corners.T).T
        return -rays[:, 2]

    def pixels_to_ground(self, uv_px: FloatArray) -> FloatArray:
        """(N, 2) pixels -> (N, 2) floor points in R (metres)."""
        uv = np.asarray(uv_px, dtype=np.float64).reshape(-1, 2)
        hom = np.column_stack([uv, np.ones(len(uv))]) @ self.img_to_r.T
        return hom[:, :2] / hom[:, 2:3]

    def ground_to_pixels(self, xy_r: FloatArray) -> FloatArray:
        """(N, 2) floor points in R -> (N, 2) pixels (u, v); NaN where not visible.

        A point is visible when it lies in front of the optical centre (z_C > 0)
        and inside the image rectangle [-0.5, W - 0.5) x [-0.5, H - 0.5).
        """
        xy = np.asarray(xy_r, dtype=np.float64).reshape(-1, 2)
        p_r = np.column_stack([xy, np.zeros(len(xy))]) - self.t_r
        p_c = p_r @ self.r_rc  # rows are R_RC^T (p - t)
        uv = np.full((len(xy), 2), np.nan)
        front = p_c[:, 2] > 1e-9
        proj = p_c[front] @ self.k.T
        uv[front] = proj[:, :2] / proj[:, 2:3]
        inside = (
            (uv[:, 0] >= -0.5)
            & (uv[:, 0] < self.width_px - 0.5)
            & (uv[:, 1] >= -0.5)
            & (uv[:, 1] < self.height_px - 0.5)
        )
        uv[~inside] = np.nan
        return uv

    def r_to_pixels(self) -> FloatArray:
        """The 3x3 P with P [x, y, 1]^T = K R_RC^T (x - t_x, y - t_y, -t_z)^T: a floor point
        in R to its homogeneous pixel (no bounds test; the third entry is z_C)."""
        t = self.t_r
        drop = np.array([[1.0, 0.0, -t[0]], [0.0, 1.0, -t[1]], [0.0, 0.0, -t[2]]])
        return self.k @ self.r_rc.T @ drop

    def footprint_r(self) -> FloatArray:
        """The floor quadrilateral the image covers, (4, 2) in R: TL, TR, BR, BL."""
        w, h = self.width_px, self.height_px
        corners = np.array([[-0.5, -0.5], [w - 0.5, -0.5], [w - 0.5, h - 0.5], [-0.5, h - 0.5]])
        return self.pixels_to_ground(corners)
