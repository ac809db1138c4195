"""The map prior of the lane: registration to seen waypoints, continuation, gating."""

from __future__ import annotations

import math

import numpy as np
import pytest

from protocol.geometry import FloatArray, Pose2D, fillet_polyline, project_onto_polyline
from robot_agent.control.lane_prior import (
    LanePrior,
    PriorPolyline,
    continue_along_prior,
    orient_prior,
    register_prior,
)

# the s-curve of maps/test_courses.yaml: a left then a right quarter arc of R 1.25 m
S_CURVE = fillet_polyline(
    np.array([[2.0, 9.0], [6.0, 9.0], [6.0, 12.0], [10.0, 12.0]]), [None, 1.25, 1.25, None], 0.01
)
DRIFT = Pose2D(0.03, -0.02, math.radians(0.6))  # agent_T_map: a pose sensor that drifted


def _seen(
    centreline: FloatArray, x_from: float, length_m: float, noise_m: float = 0.0
) -> FloatArray:
    """Waypoints every 0.15 m on ``length_m`` of the lane from x = ``x_from``, in agent G."""
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(centreline, axis=0), axis=1))])
    s0 = float(np.interp(x_from, centreline[:, 0], s))  # the lead-in runs along +x
    at = np.arange(s0, s0 + length_m, 0.15)
    pts = np.column_stack([np.interp(at, s, centreline[:, 0]), np.interp(at, s, centreline[:, 1])])
    rng = np.random.default_rng(7)
    return DRIFT.apply(pts) + rng.normal(0.0, noise_m, pts.shape)


def _max_gap(points: FloatArray, transform: Pose2D, truth: Pose2D) -> float:
    """Largest distance between where two transforms put the same map points."""
    return float(np.max(np.linalg.norm(transform.apply(points) - truth.apply(points), axis=1)))


def test_registration_recovers_the_drift_from_a_seen_curve() -> None:
    prior = PriorPolyline(S_CURVE)
    seen = _seen(S_CURVE, 4.2, 1.2, noise_m=0.002)  # lead-in and the start of the left arc
    fit = register_prior(prior, seen, initial=Pose2D(), max_residual_m=0.015, iterations=12)
    assert fit.accepted and fit.points == len(seen)
    assert fit.residual_rms_m < 0.004
    window = DRIFT.inverse().apply(seen)
    assert _max_gap(window, fit.agent_T_map, DRIFT) < 0.005
    assert fit.agent_T_map.yaw_rad == pytest.approx(DRIFT.yaw_rad, abs=math.radians(0.3))


def test_on_a_straight_the_shift_along_the_lane_stays_at_the_last_estimate() -> None:
    prior = PriorPolyline(S_CURVE)
    seen = _seen(S_CURVE, 2.2, 1.0)  # straight lead-in only: the along-lane shift is unseen
    fit = register_prior(prior, seen, initial=Pose2D(), max_residual_m=0.015)
    assert fit.accepted and fit.residual_rms_m < 0.001
    # the lateral offset of the drift is found on the straight; the shift along x is not
    on_lane = fit.agent_T_map.apply(np.array([[3.0, 9.0]]))[0]
    truth = DRIFT.apply(np.array([[3.0, 9.0]]))[0]
    assert on_lane[1] == pytest.approx(truth[1], abs=0.003)
    assert on_lane[0] == pytest.approx(3.0, abs=0.002)


def test_continuation_follows_the_arc_within_a_centimetre() -> None:
    prior = PriorPolyline(S_CURVE)
    seen = _seen(S_CURVE, 4.2, 1.0, noise_m=0.002)
    fit = register_prior(prior, seen, initial=Pose2D(), max_residual_m=0.015, iterations=12)
    yaws = np.zeros(len(seen))
    path, path_yaws = continue_along_prior(
        seen, yaws, prior, fit.agent_T_map, extend_m=2.0, spacing_m=0.15
    )
    added = path[len(seen) :]
    assert len(added) == 13  # 2 m at 0.15 m
    true_lane = DRIFT.apply(S_CURVE)
    errors = [abs(project_onto_polyline(true_lane, p)[0]) for p in added]
    assert max(errors) < 0.01
    # the lane turns left through the first arc: the continuation's direction with it
    assert path_yaws[-1] - path_yaws[len(seen)] > math.radians(60)


def test_continuation_stops_short_of_a_taped_corner_and_at_the_lane_end() -> None:
    corner = fillet_polyline(
        np.array([[0.0, 0.0], [2.0, 0.0], [2.0, 2.0]]), [None, None, None], 0.01
    )
    prior = PriorPolyline(corner)
    assert prior.sharp_s_m == pytest.approx([2.0], abs=0.01)
    seen = np.column_stack([np.arange(0.5, 1.4, 0.15), np.zeros(6)])
    path, _ = continue_along_prior(seen, np.zeros(6), prior, Pose2D(), extend_m=3.0, spacing_m=0.15)
    assert path[-1, 0] <= 2.0 - 0.15 + 1e-9 and np.allclose(path[:, 1], 0.0, atol=1e-9)
    straight = PriorPolyline(np.array([[0.0, 0.0], [1.6, 0.0]]))
    path, _ = continue_along_prior(
        seen, np.zeros(6), straight, Pose2D(), extend_m=3.0, spacing_m=0.15
    )
    assert path[-1, 0] <= 1.6 + 1e-9


def test_a_lane_that_does_not_match_the_prior_is_rejected_and_not_continued() -> None:
    # the camera followed a straight tape on past where the map lane turns left
    straight_on = np.column_stack([np.arange(4.0, 6.6, 0.15), np.full(18, 9.0)])
    lane_prior = LanePrior(
        S_CURVE, fit_length_m=2.0, max_residual_m=0.015, max_offset_m=0.3, extend_m=2.0
    )
    fit = lane_prior.observe(straight_on)
    # sliding the prior 1.5 m along the lane fits part of it: more than any pose drift
    assert not fit.accepted and fit.offset_m > 1.0
    assert lane_prior.rejected_fits == 1
    assert lane_prior.extend(straight_on, np.zeros(18), spacing_m=0.15) is None


def test_the_prior_is_turned_to_the_direction_of_travel() -> None:
    prior = PriorPolyline(S_CURVE[::-1])
    seen = _seen(S_CURVE, 3.0, 0.6)
    oriented = orient_prior(prior, seen)
    assert oriented.points[0] == pytest.approx(S_CURVE[0], abs=1e-9)
    lane_prior = LanePrior(
        S_CURVE[::-1], fit_length_m=1.0, max_residual_m=0.015, max_offset_m=0.3, extend_m=1.0
    )
    lane_prior.observe(seen)
    extended = lane_prior.extend(seen, np.zeros(len(seen)), spacing_m=0.15)
    assert extended is not None
    assert extended[0][-1, 0] > seen[-1, 0] + 0.9  # onward, toward the arc


def test_a_prior_needs_two_points() -> None:
    with pytest.raises(ValueError, match="lane_prior_g needs at least two points, got 1"):
        PriorPolyline(np.array([[1.0, 2.0]]))


def test_a_lane_of_another_shape_leaves_a_residual_over_the_gate() -> None:
    # a 0.6 m arc where the map has 1.25 m: no rigid motion lays one on the other
    turn = np.linspace(0.0, math.pi / 2, 12)
    tight = np.column_stack([4.75 + 0.6 * np.sin(turn), 9.0 + 0.6 * (1.0 - np.cos(turn))])
    seen = np.vstack([np.column_stack([np.arange(3.95, 4.75, 0.15), np.full(6, 9.0)]), tight])
    fit = register_prior(
        PriorPolyline(S_CURVE), seen, initial=Pose2D(), max_residual_m=0.015, max_offset_m=10.0
    )
    assert not fit.accepted and fit.residual_rms_m > 0.015
