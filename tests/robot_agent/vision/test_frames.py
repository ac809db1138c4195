"""Image -> BEV -> C1 -> C2 -> G (paper Eq. 1-4): property tests of the transforms."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from protocol.geometry import Pose2D
from protocol.robot import CameraSpec, PoseSensorSpec
from robot_agent.vision.bev import project_ground_points
from robot_agent.vision.frames import (
    bev_to_global,
    c1_to_global,
    c2_T_c1_from,
    g_T_c1,
    global_to_c1,
    image_to_c1,
)
from robot_agent.vision.settings import VisionSettings

coord = st.floats(-50.0, 50.0, allow_nan=False)
yaw = st.floats(-math.pi, math.pi, allow_nan=False)
poses = st.builds(Pose2D, coord, coord, yaw)
mounts = st.builds(Pose2D, st.floats(-0.5, 0.5), st.floats(-0.3, 0.3), st.floats(-0.3, 0.3))
points = st.lists(st.tuples(st.floats(0.2, 1.2), st.floats(-0.4, 0.4)), min_size=1, max_size=8)


@given(poses, mounts, points)
def test_c1_global_round_trip(g_T_c2: Pose2D, c2_T_c1: Pose2D, pts: list) -> None:
    p = np.array(pts)
    back = global_to_c1(c1_to_global(p, g_T_c2, c2_T_c1), g_T_c2, c2_T_c1)
    assert np.allclose(back, p, atol=1e-9)


@given(poses, mounts, points)
def test_eq3_is_the_composition_of_both_transforms(
    g_T_c2: Pose2D, c2_T_c1: Pose2D, pts: list
) -> None:
    p = np.array(pts)
    chained = g_T_c2.apply(c2_T_c1.apply(p))
    assert np.allclose(c1_to_global(p, g_T_c2, c2_T_c1), chained, atol=1e-9)
    # and with homogeneous matrices, as the paper writes Eq. 3
    m = g_T_c2.matrix() @ c2_T_c1.matrix()
    homog = np.column_stack([p, np.ones(len(p))]) @ m.T
    assert np.allclose(c1_to_global(p, g_T_c2, c2_T_c1), homog[:, :2], atol=1e-9)


@given(poses, mounts, points)
def test_rigid_transform_keeps_distances(g_T_c2: Pose2D, c2_T_c1: Pose2D, pts: list) -> None:
    p = np.array(pts)
    g = c1_to_global(p, g_T_c2, c2_T_c1)
    assert np.allclose(np.hypot(*(p - p[0]).T), np.hypot(*(g - g[0]).T), atol=1e-9)


@given(poses, mounts, mounts)
def test_g_T_c1_composition_is_associative(a: Pose2D, b: Pose2D, c: Pose2D) -> None:
    left = g_T_c1(g_T_c1(a, b), c)
    right = g_T_c1(a, g_T_c1(b, c))
    assert math.isclose(left.x_m, right.x_m, abs_tol=1e-9)
    assert math.isclose(left.y_m, right.y_m, abs_tol=1e-9)
    assert math.isclose(math.cos(left.yaw_rad - right.yaw_rad), 1.0, abs_tol=1e-12)


@given(poses, st.floats(0, 170), st.floats(0, 116))
def test_bev_pixel_to_global_through_eq1(g_T_c2: Pose2D, row: float, col: float) -> None:
    grid = VisionSettings().grid()
    c2_T_c1 = c2_T_c1_from(PoseSensorSpec(), CameraSpec())
    g = bev_to_global(np.array([[row, col]]), grid, g_T_c2, c2_T_c1)
    c1 = grid.bev_to_c1(np.array([[row, col]]))
    assert np.allclose(global_to_c1(g, g_T_c2, c2_T_c1), c1, atol=1e-9)


def test_c2_T_c1_from_the_robot_description() -> None:
    """T265 at 0.22 m and D435i at 0.26 m on the robot's axis: C1 is 4 cm ahead of C2."""
    pose = c2_T_c1_from(PoseSensorSpec(), CameraSpec())
    assert math.isclose(pose.x_m, 0.04) and pose.y_m == 0.0 and pose.yaw_rad == 0.0
    yawed = c2_T_c1_from(PoseSensorSpec(mount_yaw_rad=0.1), CameraSpec(mount_yaw_rad=0.3))
    assert math.isclose(yawed.yaw_rad, 0.2)


@given(points)
def test_image_pixels_back_to_the_floor(pts: list) -> None:
    cam = CameraSpec()
    p = np.array(pts)
    assert np.allclose(image_to_c1(project_ground_points(cam, p), cam), p, atol=1e-9)
