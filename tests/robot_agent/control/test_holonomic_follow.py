"""Standalone holonomic lane following: blended course, independent heading."""

from __future__ import annotations

import math

import numpy as np
import pytest
from control_harness import run_lane, straight_lane

from protocol.geometry import Pose2D, wrap_angle
from robot_agent.control.holonomic_follow import heading_rate, holonomic_course
from robot_agent.settings import AgentSettings


def test_course_is_the_blended_heading_relative_to_the_robot() -> None:
    robot = Pose2D(0.0, -0.5, math.pi / 2)  # far right of the lane, facing across it
    course, d = holonomic_course(robot, np.array([0.3, 0.0]), 0.0, blend_distance_m=0.08)
    assert d == pytest.approx(0.5)
    chi = math.atan2(0.5, 0.3) * math.tanh(0.5 / 0.08)
    assert wrap_angle(course + robot.yaw_rad) == pytest.approx(chi)


def test_heading_rate_turns_toward_the_lane_plus_offset() -> None:
    assert heading_rate(0.0, 0.3, gain_per_s=2.0) == pytest.approx(0.6)
    assert heading_rate(math.pi / 2, 0.0, gain_per_s=2.0, heading_offset_rad=math.pi / 2) == 0.0
    # across the wrap: from 179 deg to -179 deg is +2 deg
    assert heading_rate(math.radians(179), math.radians(-179), gain_per_s=1.0) == pytest.approx(
        math.radians(2)
    )


def test_follows_the_lane_sideways_with_its_narrow_side_forward() -> None:
    cfg = AgentSettings(standalone_heading_offset_rad=math.pi / 2)
    trace = run_lane(
        "paper", "standalone", straight_lane(), lateral_m=0.15, distance_m=4.0, settings=cfg
    )
    e, s = trace.array("cross_track_m"), trace.array("s_m")
    assert float(np.max(np.abs(e[s >= 3.0]))) < 0.01
    facing = trace.array("heading_error_rad")[s >= 3.0]
    assert np.allclose(facing, math.pi / 2, atol=math.radians(1.0))
    vx, vy, _ = trace.twists[-1]
    assert abs(vy) > 10 * abs(vx)  # the wheels drive it sideways
