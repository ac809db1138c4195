"""Mecanum kinematics: DESIGN.md's signs, the pseudo-inverse, uniform saturation."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocol.robot import MecanumSpec
from robot_agent.control.allocation import towing_twist
from robot_agent.control.mecanum import (
    body_twist,
    forward_matrix,
    inverse_matrix,
    limit_wheel_acceleration,
    saturate_twist,
    wheel_speeds,
)

SPEC = MecanumSpec()  # R_w 0.05 m, l_x 0.20 m, l_y 0.18 m, 30 rad/s
LEVER_M = 0.38
speeds = st.floats(-1.5, 1.5, allow_nan=False)


def test_forward_drive_turns_every_wheel_forward_at_v_over_radius() -> None:
    np.testing.assert_allclose(wheel_speeds(np.array([0.5, 0.0, 0.0]), SPEC), [10.0] * 4)


def test_sideways_left_drive_matches_design_signs() -> None:
    # w1 = (vx - vy)/R: FL and RR run backward, FR and RL forward, for a move to the left
    np.testing.assert_allclose(
        wheel_speeds(np.array([0.0, 0.5, 0.0]), SPEC), [-10.0, 10.0, 10.0, -10.0]
    )


def test_counter_clockwise_rotation_runs_the_right_side_forward() -> None:
    w = wheel_speeds(np.array([0.0, 0.0, 1.0]), SPEC)
    np.testing.assert_allclose(w, np.array([-1.0, 1.0, -1.0, 1.0]) * LEVER_M / 0.05)


def test_closed_form_pseudo_inverse_equals_numpy_pinv() -> None:
    np.testing.assert_allclose(
        forward_matrix(SPEC), np.linalg.pinv(inverse_matrix(SPEC)), atol=1e-12
    )


@given(
    radius=st.floats(0.02, 0.2),
    lx=st.floats(0.05, 0.5),
    ly=st.floats(0.05, 0.5),
    vx=speeds,
    vy=speeds,
    wz=st.floats(-3.0, 3.0),
)
def test_forward_kinematics_inverts_inverse_kinematics(
    radius: float, lx: float, ly: float, vx: float, vy: float, wz: float
) -> None:
    spec = MecanumSpec(wheel_radius_m=radius, half_wheelbase_m=lx, half_track_m=ly)
    twist = np.array([vx, vy, wz])
    np.testing.assert_allclose(body_twist(wheel_speeds(twist, spec), spec), twist, atol=1e-9)


def test_wheels_fighting_each_other_project_out_least_squares() -> None:
    # (1, 1, -1, -1), front pushing against rear, is orthogonal to every column of M:
    # no rigid motion. M+ keeps the forward part of (3, 3, 1, 1) = 2 (1, 1, 1, 1) + that.
    np.testing.assert_allclose(inverse_matrix(SPEC).T @ [1.0, 1.0, -1.0, -1.0], 0.0, atol=1e-12)
    np.testing.assert_allclose(
        body_twist(np.array([3.0, 3.0, 1.0, 1.0]), SPEC), [0.1, 0.0, 0.0], atol=1e-12
    )


def test_saturation_scales_the_whole_twist_to_the_wheel_limit() -> None:
    twist = np.array([1.2, 0.6, 0.8])
    out = saturate_twist(twist, SPEC)
    assert float(np.max(np.abs(out.wheel_radps))) == pytest.approx(SPEC.max_wheel_speed_radps)
    assert out.scale < 1.0
    np.testing.assert_allclose(out.twist, twist * out.scale)
    np.testing.assert_allclose(out.wheel_radps, wheel_speeds(out.twist, SPEC))


def test_saturation_leaves_a_feasible_twist_alone() -> None:
    out = saturate_twist(np.array([0.3, -0.1, 0.2]), SPEC)
    assert out.scale == 1.0
    np.testing.assert_allclose(out.twist, [0.3, -0.1, 0.2])


@given(v=st.floats(-2.0, 2.0), omega=st.floats(-4.0, 4.0), l_v=st.floats(0.4, 0.9))
def test_saturated_towing_twist_keeps_the_no_slip_constraint(
    v: float, omega: float, l_v: float
) -> None:
    out = saturate_twist(towing_twist(v, omega, l_v), SPEC)
    assert abs(out.twist[1] - l_v * out.twist[2]) <= 1e-12
    assert float(np.max(np.abs(out.wheel_radps))) <= SPEC.max_wheel_speed_radps + 1e-9


def test_wheel_acceleration_limit_scales_every_change_by_one_factor() -> None:
    previous = wheel_speeds(towing_twist(0.2, 0.1, 0.64), SPEC)
    target = wheel_speeds(towing_twist(0.6, -0.4, 0.64), SPEC)
    dt = 0.02
    out = limit_wheel_acceleration(target, previous, dt, SPEC)
    change = out - previous
    assert float(np.max(np.abs(change))) == pytest.approx(SPEC.max_wheel_accel_radps2 * dt)
    ratio = change / (target - previous)
    np.testing.assert_allclose(ratio, ratio[0])
    twist = body_twist(out, SPEC)
    assert abs(twist[1] - 0.64 * twist[2]) < 1e-12


def test_a_malformed_twist_is_rejected_with_its_shape() -> None:
    with pytest.raises(ValueError, match=r"twist must be \(vx_mps, vy_mps, wz_radps\).*\(2,\)"):
        wheel_speeds(np.array([1.0, 2.0]), SPEC)
