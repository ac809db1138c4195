"""Circle-intersection waypoints: spacing r on straight and curved centrelines."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot_agent.vision.waypoints import circle_waypoints, resample_polyline

R_M = 0.10


def _spacing(points: np.ndarray) -> np.ndarray:
    return np.hypot(*np.diff(points, axis=0).T)


def _distance_to_polyline(line: np.ndarray, p: np.ndarray) -> float:
    a, b = line[:-1], line[1:]
    ab = b - a
    t = np.clip(((p - a) * ab).sum(axis=1) / (ab * ab).sum(axis=1), 0.0, 1.0)
    return float(np.min(np.hypot(*(a + t[:, None] * ab - p).T)))


def test_straight_centreline_gives_spacing_r_from_the_first_point() -> None:
    line = np.array([[0.25, 0.02], [1.10, 0.09]])  # two vertices, slightly yawed
    wp = circle_waypoints(line, R_M)
    assert np.allclose(wp[0], line[0])
    assert np.all(np.abs(_spacing(wp) - R_M) < 1e-3)
    length = float(np.hypot(*(line[1] - line[0])))
    assert len(wp) == math.floor(length / R_M) + 1


@pytest.mark.parametrize("radius_m", [0.3, 0.8, 2.0])
def test_curved_centreline_gives_spacing_r_and_points_on_the_curve(radius_m: float) -> None:
    a = np.linspace(0.0, math.pi / 2, 300)
    arc = np.column_stack([radius_m * np.sin(a), radius_m * (1 - np.cos(a))])
    wp = circle_waypoints(arc, R_M)
    assert len(wp) >= 4
    assert np.all(np.abs(_spacing(wp) - R_M) < 1e-3)
    # every waypoint lies on the (sampled) arc, not on a chord shortcut
    assert max(_distance_to_polyline(arc, p) for p in wp) < 1e-4


def test_coarse_trace_of_a_curve_still_gives_exact_chords() -> None:
    """The traced centreline has 8 cm steps; chords are r regardless of the sampling."""
    a = np.arange(0.0, math.pi / 2, 0.08 / 0.6)
    coarse = np.column_stack([0.6 * np.sin(a), 0.6 * (1 - np.cos(a))])
    wp = circle_waypoints(coarse, R_M)
    assert np.all(np.abs(_spacing(wp) - R_M) < 1e-3)


def test_max_points_is_the_papers_n() -> None:
    line = np.array([[0.0, 0.0], [5.0, 0.0]])
    assert len(circle_waypoints(line, R_M, max_points=10)) == 10


def test_line_shorter_than_r_gives_only_the_start() -> None:
    wp = circle_waypoints(np.array([[0.0, 0.0], [0.05, 0.0]]), R_M)
    assert wp.shape == (1, 2)


def test_spacing_must_be_positive() -> None:
    with pytest.raises(ValueError, match="r_m must be positive"):
        circle_waypoints(np.array([[0.0, 0.0], [1.0, 0.0]]), 0.0)


def test_resample_keeps_the_ends_and_the_step() -> None:
    line = np.array([[0.0, 0.0], [1.0, 0.0], [1.0, 0.55]])
    dense = resample_polyline(line, 0.1)
    assert np.allclose(dense[0], line[0]) and np.allclose(dense[-1], line[-1])
    assert np.all(_spacing(dense)[:-1] <= 0.1 + 1e-9)
