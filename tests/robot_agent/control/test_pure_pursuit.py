"""Pure pursuit: the look-ahead point, the arc curvature, convergence."""

from __future__ import annotations

import math

import numpy as np
import pytest
from control_harness import arc_lane, run_lane, straight_lane

from protocol.geometry import Pose2D
from robot_agent.control.pure_pursuit import lookahead_point, pursuit_curvature

LINE = np.column_stack([np.arange(0.0, 3.01, 0.15), np.zeros(21)])


def test_lookahead_point_lies_on_the_path_at_the_lookahead_distance() -> None:
    ref = np.array([0.4, 0.3])
    goal = lookahead_point(ref, LINE, 1, 0.5)
    assert goal[1] == pytest.approx(0.0)
    assert goal[0] == pytest.approx(0.4 + 0.4)  # 0.3-0.4-0.5 triangle
    assert float(np.hypot(*(goal - ref))) == pytest.approx(0.5)


def test_lookahead_point_falls_back_to_the_path_ends() -> None:
    assert lookahead_point(np.array([2.9, 0.0]), LINE, 19, 0.5) == pytest.approx([3.0, 0.0])
    far = lookahead_point(np.array([-2.0, 0.0]), LINE, 0, 0.5)  # whole path outside the circle
    assert far == pytest.approx([0.0, 0.0])


def test_curvature_of_a_goal_on_a_circle_tangent_to_the_heading() -> None:
    radius = 2.0
    theta = 0.4
    goal = np.array([radius * math.sin(theta), radius * (1 - math.cos(theta))])
    assert pursuit_curvature(Pose2D(0.0, 0.0, 0.0), goal) == pytest.approx(1 / radius)
    assert pursuit_curvature(Pose2D(0.0, 0.0, 0.0), goal * [1, -1]) == pytest.approx(-1 / radius)
    assert pursuit_curvature(Pose2D(1.0, 1.0, 0.0), np.array([1.0, 1.0])) == 0.0


@pytest.mark.parametrize("mode", ["towing", "standalone"])
def test_pure_pursuit_converges_on_a_straight_lane(mode: str) -> None:
    trace = run_lane(
        "pure-pursuit",
        mode,
        straight_lane(),
        lateral_m=-0.2,
        yaw_offset_rad=math.radians(15.0),
        distance_m=4.0,  # type: ignore[arg-type]
    )
    e, s = trace.array("cross_track_m"), trace.array("s_m")
    assert np.max(np.abs(e[s >= 3.0])) < 0.01
    assert np.max(e) < 0.05


def test_pure_pursuit_tracks_a_1_5_m_curve_within_2_cm() -> None:
    trace = run_lane("pure-pursuit", "towing", arc_lane(1.5), distance_m=6.0)
    e = trace.array("cross_track_m")[trace.array("s_m") > 3.0]
    assert float(np.max(np.abs(e))) < 0.02
