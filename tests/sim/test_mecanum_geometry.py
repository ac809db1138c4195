"""Mecanum kinematics: the geometric derivation against DESIGN.md, pseudo-inverse, signs."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from protocol.robot import MecanumSpec
from sim.mecanum import (
    MecanumKinematics,
    forward_kinematics,
    inverse_kinematics,
    wheel_jacobian,
)

SPECS = [
    MecanumSpec(),
    MecanumSpec(wheel_radius_m=0.076, half_wheelbase_m=0.31, half_track_m=0.24),
]


def design_md_matrix(spec: MecanumSpec) -> np.ndarray:
    """DESIGN.md: w1 = (vx - vy - L wz)/R_w, w2 = (vx + vy + L wz)/R_w,
    w3 = (vx + vy - L wz)/R_w, w4 = (vx - vy + L wz)/R_w."""
    big_l = spec.half_wheelbase_m + spec.half_track_m
    rows = [[1, -1, -big_l], [1, 1, big_l], [1, 1, -big_l], [1, -1, big_l]]
    return np.array(rows, dtype=float) / spec.wheel_radius_m


@pytest.mark.parametrize("spec", SPECS)
def test_derived_jacobian_equals_design_md(spec: MecanumSpec) -> None:
    np.testing.assert_allclose(wheel_jacobian(spec), design_md_matrix(spec), atol=1e-12)


@pytest.mark.parametrize("spec", SPECS)
def test_m_times_pinv_is_identity_on_consistent_wheel_speeds(spec: MecanumSpec) -> None:
    m = wheel_jacobian(spec)
    m_pinv = np.linalg.pinv(m)
    np.testing.assert_allclose(m_pinv @ m, np.eye(3), atol=1e-12)
    twists = np.random.default_rng(3).normal(size=(50, 3))
    consistent = twists @ m.T  # each row is M t: in the range of M
    np.testing.assert_allclose(consistent @ (m @ m_pinv).T, consistent, atol=1e-10)
    # but M M+ is a projection of rank 3, not the 4x4 identity
    assert np.linalg.matrix_rank(m @ m_pinv) == 3


def test_inconsistent_wheel_speeds_give_least_squares_twist_and_residual() -> None:
    spec = MecanumSpec()
    m = wheel_jacobian(spec)
    fight = np.array([1.0, 1.0, -1.0, -1.0])  # front pair against rear pair: no rigid twist
    assert np.allclose(fight @ m, 0.0)
    omega = inverse_kinematics(m, np.array([0.4, -0.1, 0.3])) + 2.0 * fight
    twist, residual = forward_kinematics(m, omega)
    np.testing.assert_allclose(twist, [0.4, -0.1, 0.3], atol=1e-12)
    np.testing.assert_allclose(residual, 2.0 * fight, atol=1e-12)
    fast = MecanumKinematics(spec)
    w = tuple(float(v) for v in omega)
    # RMS rim mismatch: R_w * |2 fight| / 2 = 0.05 * 4 / 2
    assert fast.slip_mps(w, fast.twist(w)) == pytest.approx(0.10, abs=1e-12)  # type: ignore[arg-type]


def test_pure_forward_sideways_and_turning_signs() -> None:
    k = MecanumKinematics(MecanumSpec())
    forward = k.wheels(0.5, 0.0, 0.0)
    assert all(w > 0 for w in forward)
    assert forward == pytest.approx((10.0, 10.0, 10.0, 10.0))  # 0.5 m/s / 0.05 m
    w1, w2, w3, w4 = k.wheels(0.0, 0.5, 0.0)  # to the left
    assert w1 < 0 and w2 > 0 and w3 > 0 and w4 < 0
    w1, w2, w3, w4 = k.wheels(0.0, 0.0, 1.0)  # counter-clockwise
    assert w1 < 0 and w3 < 0 and w2 > 0 and w4 > 0
    assert w2 == pytest.approx(0.38 / 0.05)  # L / R_w


@settings(max_examples=60, deadline=None)
@given(
    st.floats(-2, 2, allow_nan=False),
    st.floats(-2, 2, allow_nan=False),
    st.floats(-3, 3, allow_nan=False),
)
def test_fast_path_matches_numpy_and_round_trips(vx: float, vy: float, wz: float) -> None:
    k = MecanumKinematics(SPECS[1])
    wheels = k.wheels(vx, vy, wz)
    np.testing.assert_allclose(wheels, k.m @ [vx, vy, wz], atol=1e-12)
    np.testing.assert_allclose(k.twist(wheels), [vx, vy, wz], atol=1e-9)
    assert k.slip_mps(wheels, k.twist(wheels)) < 1e-9


@pytest.mark.parametrize("spec", SPECS)
def test_the_agents_hand_written_m_matches_the_geometry(spec: MecanumSpec) -> None:
    """The agent types M from DESIGN.md; the simulator derives it: they must agree."""
    from robot_agent.control.mecanum import inverse_matrix

    np.testing.assert_allclose(inverse_matrix(spec), wheel_jacobian(spec), atol=1e-12)
