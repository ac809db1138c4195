"""The paper's blended-heading controller (Eq. 6 with DESIGN.md's corrections)."""

from __future__ import annotations

import math

import numpy as np
import pytest
from control_harness import arc_lane, run_lane, straight_lane
from hypothesis import given
from hypothesis import strategies as st

from protocol.geometry import wrap_angle
from robot_agent.control.blended_stanley import (
    advance_index,
    blend_weight,
    blended_heading,
    cross_track_distance,
    first_unpassed_index,
    lookahead_index,
    target_direction,
    waypoint_passed,
)

angles = st.floats(-math.pi, math.pi - 1e-9)
coords = st.floats(-20.0, 20.0)


@given(d=st.floats(-5.0, 5.0), d0=st.floats(0.01, 1.0))
def test_blend_weight_is_symmetric_and_in_unit_interval(d: float, d0: float) -> None:
    k = blend_weight(d, d0)
    assert k == blend_weight(-d, d0)
    assert 0.0 <= k < 1.0 or (k == 1.0 and abs(d) / d0 > 18.0)  # tanh rounds to 1.0 only far out


def test_blend_weight_values_at_its_length_scale() -> None:
    assert blend_weight(0.0, 0.08) == 0.0
    assert blend_weight(0.08, 0.08) == pytest.approx(math.tanh(1.0))
    assert blend_weight(-0.16, 0.08) == pytest.approx(math.tanh(2.0))


def test_blended_heading_goes_the_short_way_across_the_wrap() -> None:
    # lane at 179 deg, waypoint direction at -179 deg: 2 degrees apart, not 358
    psi_2, psi_1 = math.radians(179.0), math.radians(-179.0)
    halfway = blended_heading(psi_1, psi_2, 0.5)
    assert abs(wrap_angle(halfway - math.pi)) < 1e-12  # exactly 180 deg
    assert blended_heading(psi_1, psi_2, 0.0) == pytest.approx(psi_2)
    assert blended_heading(psi_1, psi_2, 1.0) == pytest.approx(psi_1)
    # a naive k psi_1 + (1 - k) psi_2 would point the other way, at 0 deg
    assert abs(wrap_angle(0.5 * psi_1 + 0.5 * psi_2 - halfway)) == pytest.approx(math.pi)


@given(psi_1=angles, psi_2=angles, k=st.floats(0.0, 1.0))
def test_blended_heading_lies_between_the_two_directions(
    psi_1: float, psi_2: float, k: float
) -> None:
    gap = wrap_angle(psi_1 - psi_2)
    out = blended_heading(psi_1, psi_2, k)
    assert abs(wrap_angle(out - psi_2) - k * gap) < 1e-9


@given(x=coords, y=coords, px=coords, py=coords, lane=angles)
def test_cross_track_equals_the_papers_sine_form(
    x: float, y: float, px: float, py: float, lane: float
) -> None:
    ref, wp = np.array([x, y]), np.array([px, py])
    paper = math.hypot(px - x, py - y) * math.sin(target_direction(ref, wp) - lane)
    assert cross_track_distance(ref, wp, lane) == pytest.approx(paper, abs=1e-9)


def test_cross_track_is_positive_right_of_the_lane() -> None:
    wp = np.array([1.0, 0.0])
    assert cross_track_distance(np.array([0.0, -0.2]), wp, 0.0) == pytest.approx(0.2)
    assert cross_track_distance(np.array([0.0, 0.2]), wp, 0.0) == pytest.approx(-0.2)


@given(
    wx=coords,
    wy=coords,
    lane=angles,
    lateral=st.floats(-3.0, 3.0),
    along=st.floats(-3.0, 3.0).filter(lambda a: abs(a) > 1e-6),
)
def test_advance_rule_is_the_papers_angle_test(
    wx: float, wy: float, lane: float, lateral: float, along: float
) -> None:
    wp = np.array([wx, wy])
    t, n = np.array([math.cos(lane), math.sin(lane)]), np.array([-math.sin(lane), math.cos(lane)])
    ref = wp - along * t + lateral * n
    psi_1 = target_direction(ref, wp)
    assert waypoint_passed(ref, wp, lane) == (abs(wrap_angle(lane - psi_1)) > math.pi / 2)


def test_advance_rule_fires_exactly_at_the_perpendicular_line() -> None:
    lane = math.radians(30.0)
    wp = np.array([2.0, 1.0])
    t, n = np.array([math.cos(lane), math.sin(lane)]), np.array([-math.sin(lane), math.cos(lane)])
    for lateral in (-0.3, 0.0, 0.25):  # a residual cross-track error does not matter
        before = wp - 1e-9 * t + lateral * n
        after = wp + 1e-9 * t + lateral * n
        assert not waypoint_passed(before, wp, lane)
        assert waypoint_passed(after, wp, lane)
    assert waypoint_passed(wp - 0.39 * t, wp, lane, lookahead_m=0.4)
    assert not waypoint_passed(wp - 0.41 * t, wp, lane, lookahead_m=0.4)


def test_advance_index_skips_passed_waypoints_but_keeps_the_last_one() -> None:
    pts = np.column_stack([np.arange(5) * 0.2, np.zeros(5)])
    yaws = np.zeros(5)
    ref = np.array([0.45, 0.03])
    assert advance_index(ref, pts, yaws, 0, lookahead_m=0.0) == 3  # 0.6 is the next ahead
    assert advance_index(ref, pts, yaws, 0, lookahead_m=0.3) == 4  # 0.6 is within 0.3
    near_end = np.array([0.75, 0.0])  # last waypoint 5 cm ahead: kept despite the lookahead
    assert advance_index(near_end, pts, yaws, 0, lookahead_m=0.3) == 4
    assert advance_index(np.array([0.81, 0.0]), pts, yaws, 0, lookahead_m=0.3) == 5  # all used
    assert first_unpassed_index(ref, pts, yaws) == 3


def test_the_lookahead_target_lies_that_far_along_a_tight_arc_not_at_its_exit() -> None:
    """On a 90 degree arc of 0.4 m no waypoint is 0.4 m ahead along its own tangent
    (R sin(s / R) < R): the old rule aimed at the exit. Along the path it is 0.4 m."""
    r, step = 0.4, 0.05
    theta = np.arange(0.0, math.pi / 2 + 1e-9, step / r)
    arc = np.column_stack([r * np.sin(theta), r * (1.0 - np.cos(theta))])
    exit_leg = np.column_stack([np.full(10, r), r + step * np.arange(1, 11)])
    pts = np.vstack([arc, exit_leg])
    yaws = np.concatenate([theta, np.full(10, math.pi / 2)])
    start = np.array([0.0, 0.0])
    j = lookahead_index(start, pts, yaws, 0, lookahead_m=0.4)
    assert j * step == pytest.approx(0.4, abs=step)  # 0.4 m of arc: 57 degrees round
    old = advance_index(start, pts, yaws, 0, lookahead_m=0.4)
    assert old >= len(arc)  # the tangent rule skipped the whole arc


def test_the_lookahead_target_on_a_straight_is_the_tangent_rules() -> None:
    pts = np.column_stack([np.arange(0.0, 3.0, 0.1), np.zeros(30)])
    yaws = np.zeros(30)
    for x in (-0.3, 0.0, 0.44, 1.7):
        ref = np.array([x, 0.02])
        i = first_unpassed_index(ref, pts, yaws)
        assert lookahead_index(ref, pts, yaws, i, lookahead_m=0.4) == advance_index(
            ref, pts, yaws, i, lookahead_m=0.4
        )
    # near the end the last waypoint is the target
    assert lookahead_index(np.array([2.8, 0.0]), pts, yaws, 29, lookahead_m=0.4) == 29


@pytest.mark.parametrize("mode", ["towing", "standalone"])
@pytest.mark.parametrize("lateral_m", [0.2, -0.2])
@pytest.mark.parametrize("yaw_deg", [15.0, -15.0])
def test_converges_from_20_cm_and_15_degrees_on_a_straight_lane(
    mode: str, lateral_m: float, yaw_deg: float
) -> None:
    trace = run_lane(
        "paper",
        mode,  # type: ignore[arg-type]
        straight_lane(),
        lateral_m=lateral_m,
        yaw_offset_rad=math.radians(yaw_deg),
        distance_m=4.0,
    )
    e, s = trace.array("cross_track_m"), trace.array("s_m")
    assert s[-1] >= 4.0
    assert np.max(np.abs(e[s >= 3.0])) < 0.01, "still off the lane after 3 m"
    overshoot = np.max(-np.sign(lateral_m) * e)
    assert overshoot < 0.05, f"crossed the lane by {overshoot:.3f} m"


@pytest.mark.parametrize("mode", ["towing", "standalone"])
def test_steady_error_on_a_1_5_m_radius_lane_is_below_2_cm(mode: str) -> None:
    trace = run_lane("paper", mode, arc_lane(1.5), distance_m=7.0)  # type: ignore[arg-type]
    e, s = trace.array("cross_track_m"), trace.array("s_m")
    on_arc = s > 3.0  # the arc starts 0.5 m after the start; leave the entry transient
    assert np.max(np.abs(e[on_arc])) < 0.02
