"""Holonomic point-to-pose moves (docking approach)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from control_harness import DRIVE, KinematicRobot

from protocol.geometry import Pose2D
from robot_agent.control.mecanum import saturate_twist
from robot_agent.control.point_to_pose import (
    PointToPoseController,
    PoseLimits,
    pose_error,
    translation_command,
)
from robot_agent.settings import AgentSettings

LIMITS = PoseLimits.from_settings(AgentSettings())


def _move(
    start: Pose2D, goal: Pose2D, max_s: float = 40.0
) -> tuple[KinematicRobot, list[np.ndarray], float]:
    robot, ctl, dt = KinematicRobot(start), PointToPoseController(LIMITS), 0.02
    twists = []
    for k in range(int(max_s / dt)):
        out = ctl.step(robot.pose, goal, dt)
        twists.append(out.twist)
        robot.drive(saturate_twist(out.twist, DRIVE).wheel_radps, dt)
        if out.reached:
            return robot, twists, k * dt
    return robot, twists, max_s


def test_reaches_a_pose_half_a_metre_sideways_and_one_metre_back() -> None:
    start = Pose2D(3.0, 2.0, math.radians(30.0))
    goal = start.compose(Pose2D(-1.0, 0.5, math.radians(10.0)))
    robot, twists, t = _move(start, goal)
    error, yaw_error = pose_error(robot.pose, goal)
    assert float(np.hypot(*error)) < 0.005
    assert abs(yaw_error) < math.radians(0.5)
    assert t < 20.0
    # backing up is capped at the reverse speed, and the move is mostly backward
    vx = np.array([tw[0] for tw in twists])
    assert float(np.min(vx)) >= -LIMITS.reverse_speed_max_mps - 1e-9
    assert float(np.min(vx)) == pytest.approx(-LIMITS.reverse_speed_max_mps, abs=0.01)


def test_the_move_never_overshoots_the_goal() -> None:
    start = Pose2D(0.0, 0.0, 0.0)
    goal = Pose2D(1.5, 0.0, 0.0)
    robot, ctl, dt = KinematicRobot(start), PointToPoseController(LIMITS), 0.02
    furthest = 0.0
    for _ in range(2000):
        out = ctl.step(robot.pose, goal, dt)
        robot.drive(saturate_twist(out.twist, DRIVE).wheel_radps, dt)
        furthest = max(furthest, robot.pose.x_m)
        if out.reached:
            break
    assert out.reached
    assert furthest <= 1.5 + 1e-3


def test_acceleration_and_speed_stay_within_the_limits() -> None:
    _, twists, _ = _move(Pose2D(0.0, 0.0, 0.0), Pose2D(2.0, 1.0, math.radians(-40.0)))
    speeds = np.array([math.hypot(tw[0], tw[1]) for tw in twists])
    assert float(np.max(speeds)) <= LIMITS.speed_max_mps + 1e-9
    wz = np.array([tw[2] for tw in twists])
    assert float(np.max(np.abs(wz))) <= LIMITS.yaw_rate_max_radps + 1e-9
    assert float(np.max(np.abs(np.diff(wz)))) / 0.02 <= LIMITS.yaw_accel_max_radps2 + 1e-9
    # the G velocity changes by at most a_max dt per step (the robot frame also turns)
    assert float(np.max(np.abs(np.diff(speeds)))) / 0.02 <= LIMITS.accel_max_mps2 + 1e-6


def test_translation_points_at_the_goal_and_respects_the_envelope() -> None:
    v = translation_command(np.array([0.01, 0.0]), 0.0, LIMITS)
    assert v == pytest.approx([LIMITS.position_gain_per_s * 0.01, 0.0])
    backward = translation_command(np.array([-2.0, 0.0]), 0.0, LIMITS)
    assert backward == pytest.approx([-LIMITS.reverse_speed_max_mps, 0.0])
    facing_away = translation_command(np.array([-2.0, 0.0]), math.pi, LIMITS)  # goal ahead
    assert facing_away == pytest.approx([-LIMITS.speed_max_mps, 0.0])
