"""The shared yaw-rate limits and the jerk-limited step behind them and the speed profile."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import assume, example, given
from hypothesis import strategies as st

from robot_agent.control.limits import (
    jerk_limited_step,
    lateral_yaw_rate_limit,
    limit_yaw_rate,
    rate_limit,
)

DT = 0.01  # [s]
LIMITS = {
    "dt_s": DT,
    "yaw_rate_max_radps": 1.0,
    "yaw_accel_max_radps2": 2.5,
    "yaw_jerk_max_radps3": 8.0,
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


@given(start=st.floats(-1.0, 1.0), target=st.floats(-1.0, 1.0), rate=st.floats(-0.5, 0.5))
# the ramp-down ends one jerk step plus 1e-9 rad/s above zero as it lands: stopping dead
# there would be a jerk of 8.0000001 rad/s^3
@example(start=1.0, target=0.0, rate=1e-9)
def test_jerk_limited_step_reaches_any_target_within_both_limits(
    start: float, target: float, rate: float
) -> None:
    # from a state that cannot stop in time an overshoot is unavoidable; the step then
    # lands on the target instead (tested below), trading jerk for no overshoot
    toward = rate * (target - start) > 0.0
    assume(not toward or rate * rate / (2 * 8.0) + abs(rate) * DT < abs(target - start))
    value, r, rates = start, rate, [rate]
    for _ in range(2000):
        value, r = jerk_limited_step(value, r, target, DT, rate_max=2.0, jerk_max=8.0)
        rates.append(r)
        if value == target and r == 0.0:
            break
    assert value == target and r == 0.0
    assert max(abs(x) for x in rates[1:]) <= max(2.0, abs(rate)) + 1e-12
    assert float(np.max(np.abs(np.diff(rates)))) <= 8.0 * DT + 1e-12


def test_jerk_limited_step_does_not_overshoot_from_rest() -> None:
    value, r, peak = 0.0, 0.0, 0.0
    for _ in range(500):
        value, r = jerk_limited_step(value, r, 0.3, DT, rate_max=2.0, jerk_max=8.0)
        peak = max(peak, value)
    assert peak <= 0.3 and value == 0.3


def test_yaw_rate_is_clipped_by_the_seat_lateral_acceleration() -> None:
    # at 0.8 m/s, 0.5 m/s^2 allows 0.625 rad/s even though omega_max is 1.0
    omega, rate, peak = 0.0, 0.0, 0.0
    for _ in range(300):
        omega, rate = limit_yaw_rate(
            2.0, 0.8, previous_radps=omega, previous_rate_radps2=rate, **LIMITS
        )
        peak = max(peak, omega)
    assert omega == pytest.approx(0.625) and peak <= 0.625 + 1e-12


def test_yaw_acceleration_is_bounded_by_lateral_jerk_at_speed() -> None:
    # at 0.6 m/s the lateral jerk bound 1.0 / 0.6 rad/s^2 is tighter than 2.5 rad/s^2
    omega, rate = 0.0, 0.0
    rates = []
    for _ in range(100):
        omega, rate = limit_yaw_rate(
            1.0, 0.6, previous_radps=omega, previous_rate_radps2=rate, **LIMITS
        )
        rates.append(rate)
    assert max(rates) == pytest.approx(1.0 / 0.6)
    assert float(np.max(np.abs(np.diff([0.0, *rates])))) <= 8.0 * DT + 1e-12
    assert omega == pytest.approx(0.5 / 0.6)  # ends at the lateral bound a_lat / v


def test_a_speed_increase_never_leaves_omega_above_the_lateral_bound() -> None:
    omega, _ = limit_yaw_rate(1.0, 1.0, previous_radps=1.0, previous_rate_radps2=0.0, **LIMITS)
    assert omega == pytest.approx(0.5)


def test_a_state_that_cannot_stop_in_time_lands_on_the_target() -> None:
    value, _ = jerk_limited_step(0.0, 1.0, 0.005, DT, rate_max=2.0, jerk_max=8.0)
    assert value == 0.005  # not beyond it
