"""The virtual arc at a corner: tangent to both segments, radius r_arc; corner detection."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot_agent.vision.corners import (
    CornerSettings,
    corner_path,
    detect_corner,
    fillet_arc,
    fit_line,
    intersect_lines,
    is_straight,
)
from robot_agent.vision.waypoints import circle_waypoints

R_ARC_M = 0.5


def _line_distance(p: np.ndarray, point: np.ndarray, direction: np.ndarray) -> float:
    rel = p - point
    return abs(float(direction[0] * rel[1] - direction[1] * rel[0]))


@pytest.mark.parametrize("turn_deg", [90.0, -90.0, 60.0, -120.0])
def test_arc_is_tangent_to_both_segments_with_radius_r_arc(turn_deg: float) -> None:
    vertex = np.array([0.9, 0.05])
    d_in = np.array([math.cos(0.1), math.sin(0.1)])
    out_angle = 0.1 + math.radians(turn_deg)
    d_out = np.array([math.cos(out_angle), math.sin(out_angle)])
    arc = fillet_arc(vertex, d_in, d_out, R_ARC_M)

    assert abs(arc.radius_m - R_ARC_M) < 1e-3
    # the centre is r_arc from both lines: tangent to each
    assert abs(_line_distance(arc.centre, vertex, d_in) - R_ARC_M) < 1e-3
    assert abs(_line_distance(arc.centre, vertex, d_out) - R_ARC_M) < 1e-3
    # the endpoints are the tangent points: on their line, radius perpendicular to it
    assert _line_distance(arc.start, vertex, d_in) < 1e-9
    assert _line_distance(arc.end, vertex, d_out) < 1e-9
    assert abs(float((arc.start - arc.centre) @ d_in)) < 1e-9
    assert abs(float((arc.end - arc.centre) @ d_out)) < 1e-9
    # the tangent points lie r tan(theta/2) from the vertex, before and after it
    t = R_ARC_M * math.tan(abs(math.radians(turn_deg)) / 2)
    assert np.allclose(arc.start, vertex - t * d_in) and np.allclose(arc.end, vertex + t * d_out)
    pts = arc.points(0.01)
    assert np.allclose(pts[0], arc.start) and np.allclose(pts[-1], arc.end)
    assert np.all(np.abs(np.hypot(*(pts - arc.centre).T) - R_ARC_M) < 1e-9)
    assert math.copysign(1.0, arc.turn_rad) == math.copysign(1.0, turn_deg)


def test_corner_waypoints_follow_entry_arc_exit_at_spacing_r() -> None:
    settings = CornerSettings(r_arc_m=R_ARC_M, exit_extension_m=0.3)
    vertex = np.array([1.0, 0.0])
    d_in, d_out = np.array([1.0, 0.0]), np.array([0.0, 1.0])
    arc = fillet_arc(vertex, d_in, d_out, R_ARC_M)
    path = corner_path(np.array([0.2, 0.0]), arc, d_in, d_out, vertex + 0.2 * d_out, settings)
    wp = circle_waypoints(path, 0.10)
    assert np.all(np.abs(np.hypot(*np.diff(wp, axis=0).T) - 0.10) < 1e-3)
    on_arc = np.abs(np.hypot(*(wp - arc.centre).T) - R_ARC_M) < 2e-3
    assert on_arc.sum() >= 6  # a quarter circle of 0.5 m holds 7 chords of 0.1 m
    assert wp[-1][1] > arc.end[1] + 0.2  # continues along the exit past T2


def test_detect_corner_finds_vertex_and_turn_from_a_trace() -> None:
    step = 0.08
    entry = np.column_stack([np.arange(0.25, 0.86, step), np.full(8, 0.004)])
    bend = np.array([[0.89, 0.04]])  # the tracer cuts the corner a little
    exit_ = np.column_stack([np.full(4, 0.905), 0.09 + step * np.arange(4)])
    corner = detect_corner(np.vstack([entry, bend, exit_]), 0.10, CornerSettings())
    assert corner is not None
    assert np.hypot(*(corner.vertex - [0.905, 0.004])) < 0.01
    assert abs(corner.turn_rad - math.pi / 2) < 1e-9  # snapped to square
    assert abs(corner.arc.radius_m - CornerSettings().r_arc_m) < 1e-12


def test_an_exit_stub_at_the_far_edge_is_taken_as_square() -> None:
    """The trace of the frame where seed 2195's latch froze the corner into purple's
    westward leg: the exit is two points at the far edge of the view, seen 16 degrees
    off square. Frozen as measured, the arc's exit left the tape 18 cm beside it."""
    entry = np.column_stack([0.25 + 0.08 * np.arange(10), np.full(10, 0.01)])
    stub = np.array([[1.05, 0.007], [1.072, -0.07]])
    corner = detect_corner(np.vstack([entry, stub]), 0.10, CornerSettings())
    assert corner is not None
    assert abs(corner.turn_rad + math.pi / 2) < 1e-9
    assert abs(float(corner.exit_dir @ corner.entry_dir)) < 1e-9
    # the stub fixes the exit's offset: its mean lies on the exit line
    assert _line_distance(stub.mean(axis=0), corner.vertex, corner.exit_dir) < 1e-9


def test_seed_1023s_exit_stub_23_degrees_off_is_square_too() -> None:
    entry = np.array([[0.25 + 0.08 * i, -0.059 - 0.011 * i] for i in range(10)])
    stub = np.array([[1.043, -0.168], [1.064, -0.246]])
    corner = detect_corner(np.vstack([entry, stub]), 0.10, CornerSettings())
    assert corner is not None
    assert abs(corner.turn_rad + math.pi / 2) < 1e-9


def test_a_long_exit_keeps_its_measured_angle() -> None:
    """Seen over 24 cm the exit's angle is good to ~7 degrees: a 74 degree turn stays one."""
    entry = np.column_stack([0.25 + 0.08 * np.arange(8), np.zeros(8)])
    turn = math.radians(-74.0)
    exit_ = np.array([0.85, 0.0]) + np.outer(
        0.08 * np.arange(1, 5), [math.cos(turn), math.sin(turn)]
    )
    corner = detect_corner(np.vstack([entry, exit_]), 0.10, CornerSettings())
    assert corner is not None
    assert abs(math.degrees(corner.turn_rad) + 74.0) < 0.5


def test_a_curve_is_not_a_corner() -> None:
    a = np.arange(0.0, math.pi / 2, 0.08 / 1.25)
    curve = np.column_stack([1.25 * np.sin(a), 1.25 * (1 - np.cos(a))])
    assert detect_corner(curve, 0.10, CornerSettings()) is None


def test_line_fit_and_intersection() -> None:
    pts = np.column_stack([np.linspace(0, 1, 11), 0.5 * np.linspace(0, 1, 11) + 0.1])
    centroid, direction, residual = fit_line(pts)
    assert residual < 1e-12 and direction[0] > 0
    hit = intersect_lines(centroid, direction, np.array([0.4, -5.0]), np.array([0.0, 1.0]))
    assert np.allclose(hit, [0.4, 0.3])
    with pytest.raises(ValueError, match="parallel"):
        intersect_lines(centroid, direction, centroid + 1.0, direction)


def test_straightness_needs_length_and_tolerance() -> None:
    line = np.column_stack([np.linspace(0.25, 1.0, 10), np.zeros(10)])
    assert is_straight(line, tolerance_m=0.01, min_length_m=0.3)
    assert not is_straight(line[:3], tolerance_m=0.01, min_length_m=0.3)
    bent = line.copy()
    bent[5, 1] = 0.03
    assert not is_straight(bent, tolerance_m=0.01, min_length_m=0.3)
