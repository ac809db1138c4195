"""The arc the protective field's corridor bends along, fitted to the followed path."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocol.geometry import Pose2D
from robot_agent.control.protective_field import corridor_distances_m
from robot_agent.control.swept_arc import path_arc_curvature


def arc_path(radius_m: float, *, left: bool = True, length_m: float = 4.0) -> np.ndarray:
    """A path from the origin along +x turning on a circle of ``radius_m``."""
    s = np.arange(0.0, length_m, 0.02)
    sign = 1.0 if left else -1.0
    return np.column_stack(
        [radius_m * np.sin(s / radius_m), sign * radius_m * (1 - np.cos(s / radius_m))]
    )


@given(
    radius=st.floats(1.0, 20.0),
    left=st.booleans(),
    x=st.floats(-5.0, 5.0),
    y=st.floats(-5.0, 5.0),
    yaw=st.floats(-math.pi, math.pi),
)
def test_a_robot_on_an_arc_gets_the_arcs_curvature_wherever_the_arc_lies(
    radius: float, left: bool, x: float, y: float, yaw: float
) -> None:
    where = Pose2D(x, y, yaw)
    path = where.apply(arc_path(radius, left=left))
    kappa = path_arc_curvature(path, where, from_m=0.28, to_m=2.78)
    assert kappa == pytest.approx((1.0 if left else -1.0) / radius, rel=1e-3, abs=1e-4)


def test_the_corridor_of_a_straight_lane_stays_on_it_however_the_robot_wiggles() -> None:
    lane = np.column_stack([np.linspace(-1.0, 3.0, 201), np.zeros(201)])
    on_lane = path_arc_curvature(lane, Pose2D(0.0, 0.0, 0.0), from_m=0.28, to_m=2.78)
    assert on_lane == pytest.approx(0.0, abs=1e-9)
    # yawed 1 degree right of the lane: bent back left onto it, by 2 sin(1 deg) / d
    yawed = path_arc_curvature(lane, Pose2D(0.0, 0.0, math.radians(-1.0)), from_m=0.28, to_m=2.78)
    assert yawed is not None and 0.01 < yawed < 0.02
    # a person standing on the tape 2 m ahead is in that corridor, 1.72 m from the front
    along = corridor_distances_m(
        Pose2D(0.0, 0.0, math.radians(-1.0)).inverse().apply(np.array([[2.0, 0.25]])),
        curvature_per_m=yawed,
        half_width_m=0.43,
        front_m=0.28,
    )
    assert along.tolist() == pytest.approx([1.72], abs=0.01)


def test_without_the_path_ahead_there_is_no_fit() -> None:
    lane = np.column_stack([np.linspace(-1.0, 0.5, 76), np.zeros(76)])
    # 0.22 m of path beyond the robot's front: too little to say where it drives
    assert path_arc_curvature(lane, Pose2D(0.0, 0.0, 0.0), from_m=0.28, to_m=2.78) is None
    long_lane = np.column_stack([np.linspace(-1.0, 3.0, 201), np.zeros(201)])
    # 0.4 m beside the lane: the path is not the one it drives on
    beside = Pose2D(0.0, 0.4, 0.0)
    assert path_arc_curvature(long_lane, beside, from_m=0.28, to_m=2.78) is None
    assert path_arc_curvature(long_lane[:1], Pose2D(0.0, 0.0, 0.0), from_m=0.28, to_m=2.78) is None
