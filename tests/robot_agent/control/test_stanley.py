"""Classic Stanley (Hoffmann et al. 2007) on the towing bicycle and standalone."""

from __future__ import annotations

import math

import numpy as np
import pytest
from control_harness import L_V_M, arc_lane, run_lane, straight_lane

from protocol.geometry import Pose2D
from robot_agent.control.allocation import robot_pose_from_chair, towing_twist
from robot_agent.control.stanley import (
    nearest_path_point,
    stanley_steering_angle,
    towing_yaw_rate,
)

LIMITS = {"gain_per_s": 2.0, "softening_mps": 0.3, "max_steer_rad": math.radians(60.0)}


def test_on_the_lane_the_steering_angle_is_the_heading_error() -> None:
    assert stanley_steering_angle(0.1, 0.0, 0.5, **LIMITS) == pytest.approx(0.1)


def test_cross_track_term_and_softening() -> None:
    # left of the lane by 0.1 m at 0.5 m/s: steer right by atan(2 * 0.1 / 0.8)
    assert stanley_steering_angle(0.0, 0.1, 0.5, **LIMITS) == pytest.approx(-math.atan(0.25))
    # standing still the softening speed keeps the term finite: atan(2 * 0.1 / 0.3)
    assert stanley_steering_angle(0.0, 0.1, 0.0, **LIMITS) == pytest.approx(-math.atan(0.2 / 0.3))
    assert stanley_steering_angle(0.0, 5.0, 0.0, **LIMITS) == pytest.approx(-math.radians(60.0))


def test_towing_yaw_rate_makes_the_robot_move_along_the_steering_angle() -> None:
    delta, v = math.radians(20.0), 0.5
    omega = towing_yaw_rate(delta, v, L_V_M)
    assert omega == pytest.approx(v * math.tan(delta) / L_V_M)
    vx, vy, _ = towing_twist(v, omega, L_V_M)
    # the robot centre (the bicycle's front axle) moves at delta to the chair's heading
    assert math.atan2(vy, vx) == pytest.approx(delta)


def test_nearest_path_point_is_signed_left_positive() -> None:
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 1.0]])
    yaws = np.array([0.0, 0.0, math.pi / 4])
    e, yaw = nearest_path_point(np.array([0.5, 0.2]), pts, yaws)
    assert (e, yaw) == pytest.approx((0.2, 0.0))
    e, yaw = nearest_path_point(np.array([1.5, 0.0]), pts, yaws)  # right of the second segment
    assert e == pytest.approx(-0.5 / math.sqrt(2)) and yaw == pytest.approx(math.pi / 4)
    single = nearest_path_point(np.array([3.0, -0.4]), pts[:1], yaws[:1])
    assert single == pytest.approx((-0.4, 0.0))


@pytest.mark.parametrize("mode", ["towing", "standalone"])
@pytest.mark.parametrize("yaw_deg", [15.0, -15.0])
def test_stanley_converges_on_a_straight_lane(mode: str, yaw_deg: float) -> None:
    trace = run_lane(
        "stanley",
        mode,
        straight_lane(),
        lateral_m=0.2,
        yaw_offset_rad=math.radians(yaw_deg),
        distance_m=4.0,  # type: ignore[arg-type]
    )
    e, s = trace.array("cross_track_m"), trace.array("s_m")
    assert np.max(np.abs(e[s >= 3.0])) < 0.01
    assert np.max(-e) < 0.05


def test_towing_stanley_holds_the_robot_on_a_curve_and_the_chair_offtracks() -> None:
    """Stanley regulates the front axle: on a circle of radius R the chair's axle runs
    on the inner circle sqrt(R^2 - l_v^2), the classic off-tracking of a trailer."""
    radius = 1.5
    trace = run_lane("stanley", "towing", arc_lane(radius), distance_m=6.0)
    s = trace.array("s_m")
    chair_e = trace.array("cross_track_m")[s > 3.0]
    offtrack = radius - math.sqrt(radius**2 - L_V_M**2)
    assert float(np.mean(chair_e)) == pytest.approx(offtrack, abs=0.01)  # left = inside
    # the robot centre itself stays on the lane
    last = trace.outputs[-1]
    assert abs(last.command.cross_track_m) < 0.01


def test_offtracking_formula_matches_the_docked_geometry() -> None:
    radius = 1.5
    chair_r = math.sqrt(radius**2 - L_V_M**2)
    chair = Pose2D(chair_r, 0.0, math.pi / 2)  # on the inner circle, heading tangent
    robot = robot_pose_from_chair(chair, L_V_M)
    assert math.hypot(robot.x_m, robot.y_m) == pytest.approx(radius)
