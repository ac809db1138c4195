"""Towing allocation: A from DESIGN.md, its inverse, the constraint, docked poses."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocol.geometry import Pose2D
from robot_agent.control.allocation import (
    allocation_matrix,
    chair_pose_from_robot,
    robot_pose_from_chair,
    towing_command,
    towing_twist,
    turning_radius_m,
)

L_V = 0.64


def test_allocation_matrix_is_designs_a() -> None:
    np.testing.assert_array_equal(allocation_matrix(L_V), [[1.0, 0.0], [0.0, L_V], [0.0, 1.0]])
    np.testing.assert_allclose(allocation_matrix(L_V) @ [0.5, 0.2], towing_twist(0.5, 0.2, L_V))


@given(v=st.floats(-2.0, 2.0), omega=st.floats(-3.0, 3.0), l_v=st.floats(0.3, 1.0))
def test_the_wheelchair_axle_origin_never_moves_sideways(
    v: float, omega: float, l_v: float
) -> None:
    vx, vy, wz = towing_twist(v, omega, l_v)
    # velocity of the point (-l_v, 0) of R: (vx + wz * 0, vy + wz * (-l_v))
    assert vy - l_v * wz == 0.0
    assert vx == v


@given(v=st.floats(-2.0, 2.0), omega=st.floats(-3.0, 3.0))
def test_towing_command_recovers_c_w_with_zero_residual(v: float, omega: float) -> None:
    cmd = towing_command(towing_twist(v, omega, L_V), L_V)
    assert cmd.speed_mps == pytest.approx(v, abs=1e-12)
    assert cmd.yaw_rate_radps == pytest.approx(omega, abs=1e-12)
    assert abs(cmd.axle_slip_mps) < 1e-12


def test_towing_command_reports_the_slip_of_a_holonomic_twist() -> None:
    cmd = towing_command(np.array([0.3, 0.1, 0.0]), L_V)  # pure sideways drift
    assert cmd.axle_slip_mps == pytest.approx(0.1)
    # least squares: omega = (l_v vy + wz) / (1 + l_v^2)
    assert cmd.yaw_rate_radps == pytest.approx(L_V * 0.1 / (1 + L_V**2))


def test_the_icr_lies_on_the_main_axle_at_l_h() -> None:
    v, omega = 0.5, 0.25
    l_h = turning_radius_m(v, omega)
    assert l_h == pytest.approx(2.0)
    vx, vy, wz = towing_twist(v, omega, L_V)
    # the point (-l_v, l_h) in R is (0, l_h) in W; a rigid body's velocity there is zero
    px, py = -L_V, l_h
    assert vx - wz * py == pytest.approx(0.0, abs=1e-12)
    assert vy + wz * px == pytest.approx(0.0, abs=1e-12)
    assert math.isinf(turning_radius_m(0.5, 0.0))


def test_docked_chair_origin_is_l_v_behind_the_robot_centre() -> None:
    robot = Pose2D(2.0, 1.0, math.pi / 2)  # facing +y
    chair = chair_pose_from_robot(robot, L_V)
    assert (chair.x_m, chair.y_m, chair.yaw_rad) == pytest.approx((2.0, 1.0 - L_V, math.pi / 2))


@given(x=st.floats(-50, 50), y=st.floats(-50, 50), yaw=st.floats(-math.pi, math.pi - 1e-9))
def test_robot_and_chair_poses_round_trip(x: float, y: float, yaw: float) -> None:
    robot = Pose2D(x, y, yaw)
    back = robot_pose_from_chair(chair_pose_from_robot(robot, L_V), L_V)
    assert back.x_m == pytest.approx(x, abs=1e-9)
    assert back.y_m == pytest.approx(y, abs=1e-9)
    assert math.cos(back.yaw_rad - yaw) == pytest.approx(1.0)
