"""Path following at the chair axle with the curvature fed forward (path_preview.py)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from control_harness import arc_lane, run_lane, straight_lane

from robot_agent.control.path_preview import (
    mean_curvature,
    path_frame,
    path_heading,
    preview_yaw_rate,
)

LINE = np.column_stack([np.arange(0.0, 3.01, 0.15), np.zeros(21)])


def test_path_frame_is_signed_left_and_continues_the_first_chord_back() -> None:
    e, s, _, _ = path_frame(np.array([1.0, 0.03]), LINE)
    assert (e, s) == pytest.approx((0.03, 1.0))
    # a towed chair sits 1.15 m behind the first waypoint the camera sees
    e, s, _, _ = path_frame(np.array([-1.15, -0.02]), LINE)
    assert (e, s) == pytest.approx((-0.02, -1.15))
    with pytest.raises(ValueError, match="at least two waypoints, got 1"):
        path_frame(np.zeros(2), LINE[:1])


def test_curvature_and_heading_of_a_polygon_arc() -> None:
    r, step = 0.8, 0.1
    theta = np.arange(0.0, math.pi / 2, step / r)
    arc = np.column_stack([r * np.sin(theta), r * (1.0 - np.cos(theta))])
    _, s, s_mid, heading = path_frame(arc[3], arc)
    assert mean_curvature(s, s_mid, heading, window_m=0.2) == pytest.approx(1 / r, rel=0.02)
    # continuous between chords: the tangent at a waypoint, not a chord's direction
    assert path_heading(s, s_mid, heading) == pytest.approx(theta[3], abs=1e-3)
    straight = path_frame(np.array([1.0, 0.0]), LINE)
    assert mean_curvature(1.0, *straight[2:], window_m=0.2) == pytest.approx(0.0)


def test_the_law_feeds_the_curvature_and_turns_back_to_the_path() -> None:
    # on the path and along it, the yaw rate is v kappa
    omega, _ = preview_yaw_rate(
        0.3, 0.0, 0.3, 1.25, 0.5, lateral_gain_per_m2=10, heading_gain_per_m=5
    )
    assert omega == pytest.approx(0.625)
    # 3 cm left of the path, parallel to it: turn right; linear in e near the path
    left, _ = preview_yaw_rate(
        0.0, 0.03, 0.0, 0.0, 0.5, lateral_gain_per_m2=10, heading_gain_per_m=5
    )
    twice, _ = preview_yaw_rate(
        0.0, 0.06, 0.0, 0.0, 0.5, lateral_gain_per_m2=10, heading_gain_per_m=5
    )
    assert left < 0 and twice / left == pytest.approx(2.0, rel=0.02)
    # far off the path the approach angle saturates at 90 degrees
    _, error = preview_yaw_rate(
        0.0, 5.0, 0.0, 0.0, 0.5, lateral_gain_per_m2=10, heading_gain_per_m=5
    )
    assert error == pytest.approx(math.atan(10.0), rel=0.01)


@pytest.mark.parametrize("lateral_m", [0.2, -0.2])
def test_the_chair_converges_on_a_straight_lane_without_overshoot(lateral_m: float) -> None:
    trace = run_lane(
        "preview",
        "towing",
        straight_lane(),
        lateral_m=lateral_m,
        yaw_offset_rad=0.2,
        distance_m=4.0,
    )
    e, s = trace.array("cross_track_m"), trace.array("s_m")
    assert np.max(np.abs(e[s >= 2.0])) < 0.005
    assert np.min(e * np.sign(lateral_m)) > -0.03  # at most 3 cm past the lane


@pytest.mark.parametrize(("radius_m", "bound_m"), [(0.4, 0.035), (0.8, 0.025), (1.5, 0.015)])
def test_the_chair_enters_tight_arcs_closer_than_the_papers_blend(
    radius_m: float, bound_m: float
) -> None:
    """Ideal waypoints, kinematic chassis, from a straight onto an arc: the paper's
    blend cuts the arc's entry (4.3, 3.0 and 2.6 cm at 0.4, 0.8 and 1.5 m); with the
    curvature fed forward the entry costs what the shaped yaw rate must lag."""
    lane = arc_lane(radius_m, arc_length_m=2.0)
    e = run_lane("preview", "towing", lane, distance_m=2.8).array("cross_track_m")
    paper = run_lane("paper", "towing", lane, distance_m=2.8).array("cross_track_m")
    assert float(np.max(np.abs(e))) < bound_m
    assert float(np.max(np.abs(e))) < 0.8 * float(np.max(np.abs(paper)))
