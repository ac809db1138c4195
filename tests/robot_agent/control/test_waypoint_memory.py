"""The waypoint path kept across frames: directions, merging, curve prediction, distances."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot_agent.control.waypoint_memory import (
    along_path_distance,
    before_end,
    end_curvature,
    extend_along_curvature,
    held_path_offset,
    lane_directions,
    merge_waypoints,
)

R = 1.25  # [m]


def _arc(theta_end: float, step: float = 0.08) -> np.ndarray:
    th = np.arange(0.0, theta_end + 1e-9, step)
    return np.column_stack([R * np.sin(th), R * (1 - np.cos(th))])


def test_lane_directions_are_central_differences() -> None:
    pts = np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 1.0], [2.0, 2.0]])
    yaws = lane_directions(pts)
    assert yaws == pytest.approx([0.0, math.atan2(1, 2), math.atan2(2, 1), math.pi / 2])
    with pytest.raises(ValueError, match="at least two waypoints, got 1"):
        lane_directions(pts[:1])


def test_merge_keeps_what_lies_before_the_new_frame_and_replaces_the_rest() -> None:
    held = np.column_stack([np.arange(0.0, 2.01, 0.1), np.zeros(21)])
    new = np.column_stack([np.arange(1.2, 2.5, 0.1), np.full(13, 0.01)])
    pts, yaws = merge_waypoints(
        held,
        np.zeros(21),
        new,
        np.zeros(13),
        np.array([0.5, 0.0]),
        keep_behind_m=0.3,
        min_spacing_m=0.07,
    )
    kept = pts[: len(pts) - len(new)]
    assert kept[:, 0] == pytest.approx(np.arange(0.3, 1.11, 0.1))  # 0.2 m behind: dropped
    assert pts[len(kept) :] == pytest.approx(new)
    assert len(yaws) == len(pts)


def test_merge_with_nothing_held_or_nothing_new() -> None:
    new = np.array([[0.0, 0.0], [0.1, 0.0]])
    pts, _ = merge_waypoints(
        np.zeros((0, 2)),
        np.zeros(0),
        new,
        np.zeros(2),
        np.zeros(2),
        keep_behind_m=0.3,
        min_spacing_m=0.07,
    )
    assert pts == pytest.approx(new)
    pts, _ = merge_waypoints(
        new,
        np.zeros(2),
        np.zeros((0, 2)),
        np.zeros(0),
        np.zeros(2),
        keep_behind_m=0.3,
        min_spacing_m=0.07,
    )
    assert pts == pytest.approx(new)


def test_end_curvature_of_an_arc_ignores_a_straight_lead_in() -> None:
    lead = np.column_stack([np.arange(-0.8, 0.0, 0.1), np.zeros(8)])
    pts = np.vstack([lead, _arc(0.56)])
    kappa, tangent = end_curvature(pts, fit_length_m=0.8)
    assert kappa == pytest.approx(1 / R, rel=0.05)
    assert tangent == pytest.approx(0.56, abs=0.02)


def test_a_curving_path_is_continued_on_its_circle() -> None:
    pts = _arc(0.72)
    yaws = lane_directions(pts)
    out, out_yaws = extend_along_curvature(
        pts, yaws, fit_length_m=0.5, extend_m=1.0, spacing_m=0.1, min_curvature_per_m=0.25
    )
    assert len(out) == len(pts) + 10
    radii = np.hypot(out[:, 0], out[:, 1] - R)
    assert float(np.max(np.abs(radii - R))) < 0.005
    assert out_yaws[-1] == pytest.approx(0.72 + 1.0 / R, abs=0.02)


def test_a_straight_path_is_not_continued() -> None:
    pts = np.column_stack([np.arange(0.0, 1.0, 0.1), np.zeros(10)])
    out, _ = extend_along_curvature(
        pts, np.zeros(10), fit_length_m=0.5, extend_m=1.0, spacing_m=0.1, min_curvature_per_m=0.25
    )
    assert len(out) == 10


def test_along_path_distance_and_points_not_seen_yet() -> None:
    pts = np.column_stack([np.arange(0.0, 2.01, 0.1), np.zeros(21)])
    d = along_path_distance(pts, np.array([0.3, 0.05]), np.array([1.5, -0.02]), reach_m=0.05)
    assert d == pytest.approx(1.2)
    assert along_path_distance(pts, np.zeros(2), np.array([2.5, 0.0]), reach_m=0.05) is None
    assert along_path_distance(
        pts, np.zeros(2), np.array([2.03, 0.0]), reach_m=0.05
    ) == pytest.approx(2.0)


def test_before_end_keeps_the_entry_and_drops_a_corner_exit_or_a_tape_going_on() -> None:
    entry = np.column_stack([np.arange(0.0, 1.01, 0.1), np.zeros(11)])  # east to (1, 0)
    exit_left = np.column_stack([np.full(5, 1.0), np.arange(0.1, 0.51, 0.1)])  # north
    going_on = np.column_stack([np.arange(1.1, 1.6, 0.1), np.zeros(5)])
    end = np.array([1.0, 0.0])
    # the vertex itself is the last point kept
    assert before_end(np.vstack([entry, exit_left]), end, 0.0) == 11
    assert before_end(np.vstack([entry, going_on]), end, 0.0) == 11
    # an exit seen 2 cm short of the end (drift) is to the side: dropped all the same
    early_exit = exit_left - np.array([0.02, 0.0])
    assert before_end(np.vstack([entry[:10], early_exit]), end, 0.0) == 10
    # a frame that starts at the end (the view has passed it) keeps nothing with a margin
    assert before_end(going_on, end, 0.0, margin_m=0.05) == 0
    assert before_end(entry, end, math.pi) == 0  # travelling the other way: all beyond


def test_a_stop_point_before_the_paths_start_is_measured_beside_its_first_chord() -> None:
    """Without waypoint memory the path starts ahead of a towed chair: a station 0.5 m
    before that start, on the tape's line, is 0.5 m back (not refused as 0.5 m off the
    path by the lateral check, which is meant for a leg beyond a sharp corner)."""
    path = np.column_stack([np.linspace(1.0, 2.0, 11), np.zeros(11)])
    axle = np.array([0.2, 0.01])
    station = np.array([0.5, 0.02])
    left = along_path_distance(path, axle, station, reach_m=0.3, lateral_m=0.1)
    assert left == pytest.approx(0.3, abs=1e-9)
    beside = np.array([0.5, 0.4])  # 0.4 m off the tape's line: another leg
    assert along_path_distance(path, axle, beside, reach_m=0.3, lateral_m=0.1) is None


def test_held_path_offset_is_the_lateral_shift_of_the_newest_frame() -> None:
    """The same straight tape placed 1.5 cm further left (and 4 cm further along, which
    a straight cannot show) by the newest frame: the held path moves 1.5 cm left."""
    held = np.column_stack([np.arange(0.0, 2.01, 0.1), np.zeros(21)])
    new = np.column_stack([np.arange(1.04, 2.0, 0.1), np.full(10, 0.015)])
    shift = held_path_offset(held, new)
    assert shift is not None
    assert shift == pytest.approx([0.0, 0.015], abs=1e-9)


def test_held_path_offset_follows_an_arc_and_needs_an_overlap() -> None:
    held = _arc(1.2)
    yaw = 0.6  # the normal of the overlap: the arc's direction about its middle
    new = _arc(1.2)[5:12] + 0.01 * np.array([-math.sin(yaw), math.cos(yaw)])
    shift = held_path_offset(held, new)
    assert shift is not None
    assert float(np.hypot(*shift)) == pytest.approx(0.01, abs=1e-3)
    beyond = np.column_stack([np.arange(3.0, 4.0, 0.1), np.zeros(10)])
    assert held_path_offset(held, beyond) is None  # nothing seen where the held path is
    assert held_path_offset(held, new[:2]) is None  # two points are a glimpse
