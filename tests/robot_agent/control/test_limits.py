"""The shared yaw-rate limits: magnitude, lateral acceleration, rate, lateral jerk."""

from __future__ import annotations

import math

import pytest

from robot_agent.control.limits import lateral_yaw_rate_limit, limit_yaw_rate, rate_limit

LIMITS = {
    "dt_s": 0.02,
    "yaw_rate_max_radps": 1.0,
    "yaw_accel_max_radps2": 2.5,
    "accel_lat_max_mps2": 0.5,
    "jerk_lat_max_mps3": 1.0,
}


def test_rate_limit_moves_at_most_one_step() -> None:
    assert rate_limit(1.0, 0.0, 2.0, 0.02) == pytest.approx(0.04)
    assert rate_limit(-1.0, 0.0, 2.0, 0.02) == pytest.approx(-0.04)
    assert rate_limit(0.01, 0.0, 2.0, 0.02) == 0.01


def test_lateral_bound_is_a_lat_over_speed() -> None:
    assert lateral_yaw_rate_limit(0.5, 0.5) == pytest.approx(1.0)
    assert lateral_yaw_rate_limit(-0.25, 0.5) == pytest.approx(2.0)
    assert math.isinf(lateral_yaw_rate_limit(0.0, 0.5))


def test_yaw_rate_is_clipped_by_the_seat_lateral_acceleration() -> None:
    # at 0.8 m/s, 0.5 m/s^2 allows 0.625 rad/s even though omega_max is 1.0
    out = limit_yaw_rate(2.0, 0.8, previous_radps=0.62, **LIMITS)
    assert out == pytest.approx(0.625)


def test_yaw_rate_change_is_limited_by_lateral_jerk_at_speed() -> None:
    # at 0.6 m/s the lateral jerk bound 1.0 / 0.6 rad/s^2 is tighter than 2.5 rad/s^2
    out = limit_yaw_rate(1.0, 0.6, previous_radps=0.0, **LIMITS)
    assert out == pytest.approx(1.0 / 0.6 * 0.02)
    slow = limit_yaw_rate(1.0, 0.1, previous_radps=0.0, **LIMITS)
    assert slow == pytest.approx(2.5 * 0.02)


def test_a_speed_increase_never_leaves_omega_above_the_lateral_bound() -> None:
    out = limit_yaw_rate(1.0, 1.0, previous_radps=1.0, **LIMITS)
    assert out == pytest.approx(0.5)
