"""The common Controller interface: factory, target validation, granted speed."""

from __future__ import annotations

import math

import numpy as np
import pytest

from protocol.geometry import Pose2D
from robot_agent.control.allocation import chair_pose_from_robot
from robot_agent.control.controllers import make_controller
from robot_agent.control.interface import (
    CONTROLLER_NAMES,
    LaneObservation,
    TrackingState,
    TrackingTarget,
)
from robot_agent.settings import AgentSettings

WPS = np.column_stack([np.arange(0.0, 3.0, 0.15), np.zeros(20)])
YAWS = np.zeros(20)


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
def test_factory_builds_each_named_controller(name: str) -> None:
    ctl = make_controller(name, AgentSettings())  # type: ignore[arg-type]
    assert ctl.name == name
    assert ctl.uses_waypoints == (name != "visual-servo")


def test_unknown_controller_names_the_choices() -> None:
    with pytest.raises(ValueError, match="unknown controller 'mpc'; choose one of paper, stanley"):
        make_controller("mpc", AgentSettings())  # type: ignore[arg-type]


@pytest.mark.parametrize("name", CONTROLLER_NAMES)
@pytest.mark.parametrize("towing", [True, False])
def test_every_controller_moves_at_the_granted_speed_and_steers_toward_the_lane(
    name: str, towing: bool
) -> None:
    robot = Pose2D(1.0, 0.3, 0.0)  # left of the lane, parallel to it
    state = TrackingState(robot, chair_pose_from_robot(robot, 0.64) if towing else None, 0.4)
    lane = LaneObservation(ahead_m=0.3, offset_m=-0.3, angle_rad=0.0)
    target = TrackingTarget(WPS, YAWS, 10, 0.4, lane)
    cmd = make_controller(name, AgentSettings()).compute(state, target, 0.02)  # type: ignore[arg-type]
    assert cmd.speed_mps == 0.4
    # turning right (towing, or unicycle baselines) or a course to the right (holonomic)
    assert cmd.yaw_rate_radps < 0.0 or cmd.course_rad < 0.0
    if towing:
        assert cmd.course_rad == 0.0  # a chair only rolls forward


def test_tracking_target_rejects_mismatched_arrays_and_indices() -> None:
    with pytest.raises(ValueError, match=r"waypoints_g must have shape \(N, 2\), got \(3,\)"):
        TrackingTarget(np.zeros(3), np.zeros(3), 0, 0.0)
    with pytest.raises(ValueError, match=r"lane_yaw_rad must have one entry per waypoint \(4\)"):
        TrackingTarget(np.zeros((4, 2)), np.zeros(3), 0, 0.0)
    with pytest.raises(ValueError, match="index 4 is outside the 4 waypoints"):
        TrackingTarget(np.zeros((4, 2)), np.zeros(4), 4, 0.0)


def test_tracking_state_reference_point_and_l_v() -> None:
    robot = Pose2D(2.0, 1.0, math.pi / 2)
    docked = TrackingState(robot, chair_pose_from_robot(robot, 0.64), 0.0)
    assert docked.mode == "towing" and docked.reference_pose == docked.chair_pose
    assert docked.l_v_m == pytest.approx(0.64)
    alone = TrackingState(robot, None, 0.0)
    assert alone.mode == "standalone" and alone.reference_pose == robot and alone.l_v_m == 0.0
