"""SE(2) group axioms for Pose2D, and its maps agreeing with the homogeneous matrix."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given
from hypothesis import strategies as st

from protocol.geometry import Pose2D, wrap_angle

TOL = 1e-9
coordinate = st.floats(-100.0, 100.0, allow_nan=False)
angle = st.floats(-4 * math.pi, 4 * math.pi, allow_nan=False)
poses = st.builds(Pose2D, coordinate, coordinate, angle)
points = st.lists(st.tuples(coordinate, coordinate), min_size=1, max_size=5).map(np.array)


def same(a: Pose2D, b: Pose2D, tol: float = TOL) -> bool:
    return (
        math.isclose(a.x_m, b.x_m, abs_tol=tol)
        and math.isclose(a.y_m, b.y_m, abs_tol=tol)
        and abs(wrap_angle(a.yaw_rad - b.yaw_rad)) <= tol
    )


@given(angle)
def test_wrap_angle_range_and_equivalence(a: float) -> None:
    w = wrap_angle(a)
    assert -math.pi <= w < math.pi
    assert math.isclose(math.cos(w), math.cos(a), abs_tol=TOL)
    assert math.isclose(math.sin(w), math.sin(a), abs_tol=TOL)


@given(poses)
def test_compose_with_inverse_is_identity(a: Pose2D) -> None:
    assert same(a.compose(a.inverse()), Pose2D(), 1e-9)
    assert same(a.inverse().compose(a), Pose2D(), 1e-9)


@given(poses)
def test_inverse_of_inverse(a: Pose2D) -> None:
    assert same(a.inverse().inverse(), a)


@given(poses)
def test_identity_is_neutral(a: Pose2D) -> None:
    assert same(Pose2D().compose(a), a) and same(a.compose(Pose2D()), a)


@given(poses, poses, poses)
def test_compose_is_associative(a: Pose2D, b: Pose2D, c: Pose2D) -> None:
    assert same(a.compose(b).compose(c), a.compose(b.compose(c)), 1e-8)


@given(poses, poses)
def test_inverse_of_a_product(a: Pose2D, b: Pose2D) -> None:
    assert same(a.compose(b).inverse(), b.inverse().compose(a.inverse()), 1e-8)


@given(poses, poses)
def test_compose_is_the_matrix_product(a: Pose2D, b: Pose2D) -> None:
    assert np.allclose(a.compose(b).matrix(), a.matrix() @ b.matrix(), atol=1e-9)


@given(poses, points)
def test_apply_agrees_with_the_matrix(a: Pose2D, pts: np.ndarray) -> None:
    homogeneous = np.column_stack([pts, np.ones(len(pts))])
    assert np.allclose(a.apply(pts), (homogeneous @ a.matrix().T)[:, :2], atol=1e-9)


@given(poses, poses, points)
def test_apply_of_a_product_is_apply_of_apply(a: Pose2D, b: Pose2D, pts: np.ndarray) -> None:
    assert np.allclose(a.compose(b).apply(pts), a.apply(b.apply(pts)), atol=1e-8)


@given(poses, points)
def test_inverse_undoes_apply_and_keeps_distances(a: Pose2D, pts: np.ndarray) -> None:
    moved = a.apply(pts)
    assert np.allclose(a.inverse().apply(moved), pts, atol=1e-8)
    assert np.allclose(
        np.linalg.norm(moved - moved[0], axis=1), np.linalg.norm(pts - pts[0], axis=1)
    )


@given(poses)
def test_from_matrix_round_trip(a: Pose2D) -> None:
    assert same(Pose2D.from_matrix(a.matrix()), a)


@given(poses, poses)
def test_distance_to_is_symmetric_and_invariant(a: Pose2D, b: Pose2D) -> None:
    assert math.isclose(a.distance_to(b), b.distance_to(a))
    moved = Pose2D(3.0, -2.0, 0.7)
    assert math.isclose(
        moved.compose(a).distance_to(moved.compose(b)), a.distance_to(b), abs_tol=1e-9
    )
