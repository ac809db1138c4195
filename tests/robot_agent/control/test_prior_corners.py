"""Sharp corners from the map: the prior rounded by the virtual arc, and the held path
past a corner that turns back (120-135 degrees)."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from protocol.geometry import Pose2D
from robot_agent.control.lane_prior import LanePrior, fillet_sharp_corners, has_tight_arc
from robot_agent.control.waypoint_memory import lane_directions, merge_waypoints


def _corner(turn_deg: float, leg_m: float = 5.0, step_m: float = 0.01) -> np.ndarray:
    """A tape east from (0, 0) to (leg, 0), then ``leg`` on at ``turn_deg`` (+ left)."""
    a = math.radians(turn_deg)
    n = round(leg_m / step_m)
    entry = np.column_stack([np.linspace(0.0, leg_m, n + 1), np.zeros(n + 1)])
    s = np.linspace(0.0, leg_m, n + 1)[1:]
    exit_ = np.column_stack([leg_m + s * math.cos(a), s * math.sin(a)])
    return np.vstack([entry, exit_])


@pytest.mark.parametrize("turn_deg", [45.0, -60.0, 90.0, 120.0, -135.0])
def test_a_sharp_corner_is_rounded_by_the_arc_tangent_to_both_legs(turn_deg: float) -> None:
    r = 0.5
    theta = math.radians(abs(turn_deg))
    path = fillet_sharp_corners(_corner(turn_deg), r)
    vertex = np.array([5.0, 0.0])
    # the arc passes the vertex at r (1 / cos(theta / 2) - 1): 0.04 m at 45, 0.81 m at 135
    closest = float(np.min(np.linalg.norm(path - vertex, axis=1)))
    assert closest == pytest.approx(r * (1.0 / math.cos(theta / 2.0) - 1.0), abs=0.005)
    # the entry leg is kept up to T1, r tan(theta / 2) before the vertex, and no further
    t = r * math.tan(theta / 2.0)
    on_entry = path[np.abs(path[:, 1]) < 1e-9]
    assert on_entry[:, 0].max() == pytest.approx(5.0 - t, abs=0.011)
    # no chord longer than the prior's sampling, and the ends untouched
    assert np.linalg.norm(np.diff(path, axis=0), axis=1).max() <= 0.0201
    assert np.allclose(path[0], [0.0, 0.0]) and np.allclose(path[-1], _corner(turn_deg)[-1])


def test_corners_too_close_for_their_arcs_get_smaller_ones() -> None:
    # two 90 degree left turns 0.6 m apart: r tan 45 = 0.5 m each would overlap
    pts = np.array([[0.0, 0.0], [3.0, 0.0], [3.0, 0.6], [0.0, 0.6]])
    dense = np.vstack([np.linspace(a, b, 60, endpoint=False) for a, b in itertools.pairwise(pts)])
    path = fillet_sharp_corners(np.vstack([dense, pts[-1:]]), 0.5)
    x_right = path[:, 0].max()
    assert x_right == pytest.approx(3.0, abs=1e-6)  # the short leg keeps a straight middle
    assert np.linalg.norm(np.diff(path, axis=0), axis=1).max() <= 0.06


def test_the_corner_path_from_the_map_runs_round_the_arc_onto_the_exit_leg() -> None:
    tape = _corner(135.0)
    prior = LanePrior(
        tape,
        fit_length_m=1.0,
        max_residual_m=0.015,
        max_offset_m=0.3,
        extend_m=2.0,
        corner_radius_m=0.5,
    )
    seen = np.column_stack([np.linspace(2.0, 3.0, 11), np.zeros(11)])
    assert prior.observe(seen).accepted
    path, _ = prior.through_corner(np.array([3.0, 0.0]), spacing_m=0.1, length_m=4.0) or (None, 0)
    assert path is not None
    exit_dir = np.array([math.cos(math.radians(135.0)), math.sin(math.radians(135.0))])
    end = path[-1] - np.array([5.0, 0.0])
    assert abs(float(end[0] * exit_dir[1] - end[1] * exit_dir[0])) < 0.005  # on the exit leg
    # the arc's centre lies r left of T1 = vertex - r tan(67.5 deg) east; it turns north at
    # the centre's x + r, 0.71 m short of the vertex
    assert float(np.max(path[:, 0])) == pytest.approx(
        5.0 - 0.5 * math.tan(math.radians(67.5)) + 0.5, abs=0.005
    )
    assert (
        LanePrior(
            tape, fit_length_m=1.0, max_residual_m=0.015, max_offset_m=0.3, extend_m=2.0
        ).through_corner(np.array([3.0, 0.0]), spacing_m=0.1, length_m=4.0)
        is None
    )


def test_past_a_corner_that_turns_back_the_entry_leg_is_dropped() -> None:
    """The entry leg's points lie ahead of the chair along their own direction (east), but
    the chair left them behind along the path, on the exit leg."""
    held = fillet_sharp_corners(_corner(135.0), 0.5)[::10]
    chair = Pose2D(5.0 - 1.5 * math.cos(math.radians(45.0)), 1.5 * math.sin(math.radians(45.0)))
    exit_dir = np.array([math.cos(math.radians(135.0)), math.sin(math.radians(135.0))])
    fresh = np.array([chair.x_m, chair.y_m]) + np.outer(np.arange(5, 15) * 0.1, exit_dir)
    merged, _ = merge_waypoints(
        held,
        lane_directions(held),
        fresh,
        lane_directions(fresh),
        np.array([chair.x_m, chair.y_m]),
        keep_behind_m=0.3,
        min_spacing_m=0.07,
    )
    # nothing of the entry leg (y = 0) is left before the chair's target
    assert float(np.min(merged[:, 1])) > 0.5


def test_a_tight_arc_is_told_from_a_sharp_corner_and_a_wide_arc() -> None:
    def quarter(radius_m: float) -> np.ndarray:
        a = np.linspace(-math.pi / 2, 0.0, 200)
        arc = np.column_stack([4.0 + radius_m * np.cos(a), radius_m + radius_m * np.sin(a)])
        return np.vstack([[[0.0, 0.0]], arc, [[4.0 + radius_m, 4.0]]])

    assert has_tight_arc(quarter(0.4), 1.0)
    assert has_tight_arc(quarter(0.8), 1.0)
    assert not has_tight_arc(quarter(1.25), 1.0)  # standalone keeps it in view
    for turn_deg in (45.0, 90.0, -135.0):
        assert not has_tight_arc(_corner(turn_deg), 1.0)  # the vision's virtual arc


def test_the_corner_law_steers_within_a_roundings_reach_of_the_vertex() -> None:
    """A 120 degree corner rounded at r_arc 0.5 m: its tangent points lie 0.87 m either
    side of the vertex (5, 0); with a 0.3 m margin the corner zone is 1.17 m each way."""
    tape = _corner(120.0)
    prior = LanePrior(
        tape,
        fit_length_m=1.0,
        max_residual_m=0.015,
        max_offset_m=0.3,
        extend_m=2.0,
        corner_radius_m=0.5,
    )
    assert not prior.near_corner(np.array([4.0, 0.0]), margin_m=0.3)  # not registered yet
    seen = np.column_stack([np.linspace(2.0, 3.0, 11), np.zeros(11)])
    assert prior.observe(seen).accepted
    assert not prior.near_corner(np.array([3.7, 0.0]), margin_m=0.3)
    assert prior.near_corner(np.array([3.9, 0.0]), margin_m=0.3)
    assert prior.near_corner(np.array([5.0, 0.0]), margin_m=0.3)
    square = LanePrior(tape, fit_length_m=1.0, max_residual_m=0.015, max_offset_m=0.3, extend_m=2.0)
    assert square.observe(seen).accepted
    assert not square.near_corner(np.array([5.0, 0.0]), margin_m=0.3)  # no rounding
