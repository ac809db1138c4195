"""The BEV homography from intrinsics and mount pose, and Eq. 1 (p_C1 = s p_BEV + b)."""

from __future__ import annotations

import math

import cv2
import numpy as np
import pytest

from protocol.robot import CameraSpec
from robot_agent.vision.bev import (
    BevError,
    BevGrid,
    BevTransform,
    image_to_ground,
    max_half_width_m,
    project_ground_points,
)
from robot_agent.vision.settings import VisionSettings


def _pinhole(camera: CameraSpec, x_m: float, y_m: float) -> tuple[float, float]:
    """Project a floor point in C1 by hand: depth along the pitched optical axis."""
    p, h = camera.pitch_down_rad, camera.mount_z_m
    depth = x_m * math.cos(p) + h * math.sin(p)  # along the optical axis
    down = h * math.cos(p) - x_m * math.sin(p)  # along the image's y (down)
    return camera.cx_px - camera.fx_px * y_m / depth, camera.cy_px + camera.fy_px * down / depth


def test_homography_agrees_with_the_pinhole_model() -> None:
    cam = CameraSpec()
    pts = np.array([[0.3, 0.0], [0.7, 0.2], [1.05, -0.25]])
    uv = project_ground_points(cam, pts)
    for (x, y), (u, v) in zip(pts, uv, strict=True):
        assert (u, v) == pytest.approx(_pinhole(cam, x, y), abs=1e-9)
    assert np.allclose(image_to_ground(cam, uv), pts)


def test_a_ground_point_lands_on_its_bev_pixel() -> None:
    cam = CameraSpec()
    transform = BevTransform.build(cam, VisionSettings().grid())
    grid = transform.grid
    target = np.array([0.73, -0.11])  # C1 metres
    u, v = _pinhole(cam, *target)
    image = np.zeros((cam.height_px, cam.width_px, 3), np.uint8)
    cv2.circle(image, (round(u * 16), round(v * 16)), 16 * 3, (255, 255, 255), -1, shift=4)
    bev = transform.warp(image)[..., 0].astype(np.float64)
    rows, cols = np.mgrid[0 : grid.rows, 0 : grid.cols]
    peak = np.array([(bev * rows).sum(), (bev * cols).sum()]) / bev.sum()
    expected = grid.c1_to_bev(target)[0]
    assert np.hypot(*(peak - expected)) < 0.5, f"BEV spot at {peak}, expected {expected}"
    assert np.allclose(grid.bev_to_c1(peak), target, atol=0.5 * grid.resolution_m)


def test_eq1_scale_and_bias() -> None:
    grid = BevGrid(0.005, 0.25, 1.10, -0.29, 0.29)
    assert grid.scale == -0.005
    assert np.allclose(grid.bias, [1.10, 0.29])
    assert np.allclose(grid.bev_to_c1(np.array([[0, 0]])), [[1.10, 0.29]])
    far_right_near = np.array([[grid.rows - 1, grid.cols - 1]])
    assert np.allclose(grid.bev_to_c1(far_right_near), [[0.25, -0.29]])
    p = np.array([[0.61, 0.02], [0.3, -0.2]])
    assert np.allclose(grid.bev_to_c1(grid.c1_to_bev(p)), p)


def test_default_grid_lies_inside_the_image() -> None:
    cam = CameraSpec()
    s = VisionSettings()
    assert s.bev_half_width_m <= max_half_width_m(cam, s.bev_x_min_m)
    BevTransform.build(cam, s.grid())  # does not raise


def test_a_grid_beyond_the_image_is_refused_with_the_limit() -> None:
    with pytest.raises(BevError, match=r"outside the 640x480 image.*at most 0\.30"):
        BevTransform.build(CameraSpec(), BevGrid(0.005, 0.25, 1.10, -0.45, 0.45))


def test_wrong_image_size_is_refused() -> None:
    transform = BevTransform.build(CameraSpec(), VisionSettings().grid())
    with pytest.raises(BevError, match=r"320x240.*640x480"):
        transform.warp(np.zeros((240, 320, 3), np.uint8))


def test_empty_extent_is_refused() -> None:
    with pytest.raises(BevError, match="x extent"):
        BevGrid(0.01, 1.0, 1.0, -0.2, 0.2)
