"""The lane-loss recovery budget, and the towed chair's pivot at a transfer."""

from __future__ import annotations

import math

import numpy as np
import pytest

from protocol.robot import WHEELCHAIR_CATALOG
from robot_agent.mission.recovery import MAX_RECOVERIES, RecoveryBudget
from robot_agent.mission.transfers import (
    PIVOT_ACCEL_RADPS2,
    PIVOT_JERK_RADPS3,
    PIVOT_RATE_RADPS,
    Pivot,
)


def test_losses_in_a_row_exhaust_the_budget() -> None:
    budget = RecoveryBudget()
    assert [budget.spend() for _ in range(MAX_RECOVERIES + 1)] == [True, True, False]


def test_seed_2195s_three_losses_on_one_edge_each_get_a_retry() -> None:
    """Losses 1 m and 3 m into the edge, each tracked clear of, then one at 19 m."""
    budget = RecoveryBudget()
    assert budget.spend()
    budget.track(travelled_m=2.1, tracking=True, lane_in_view=True)  # 1 m -> 3 m
    assert budget.spend()
    budget.track(travelled_m=16.0, tracking=True, lane_in_view=True)  # 3 m -> 19 m
    assert budget.spend(), "a loss 16 m past the last recovery was refused a retry"


@pytest.mark.parametrize(
    ("travelled_m", "tracking", "lane_in_view"),
    [(1.9, True, True), (5.0, False, True), (5.0, True, False)],
)
def test_a_loss_is_over_only_when_tracked_clear_with_the_tape_in_view(
    travelled_m: float, tracking: bool, lane_in_view: bool
) -> None:
    budget = RecoveryBudget()
    assert budget.spend() and budget.spend()
    budget.track(travelled_m=travelled_m, tracking=tracking, lane_in_view=lane_in_view)
    assert not budget.spend()


def test_a_new_edge_restores_the_budget() -> None:
    budget = RecoveryBudget()
    assert budget.spend() and budget.spend()
    budget.reset()
    assert budget.spend()


def _pivot_through(turn_rad: float, dt: float = 0.02) -> tuple[np.ndarray, float]:
    """Turn a heading by ``turn_rad`` on the pivot's omegas (the heading follows them
    exactly): the omegas, and the heading error left when the pivot says done."""
    pivot, heading = Pivot(), 0.0
    omegas: list[float] = []
    for _ in range(5000):
        omega = pivot.step(turn_rad - heading, dt)
        if omega is None:
            return np.array(omegas), turn_rad - heading
        omegas.append(omega)
        heading += omega * dt
    raise AssertionError("the pivot never ended")


def test_the_pivot_turns_a_half_turn_within_its_rate_acceleration_and_jerk() -> None:
    dt = 0.02
    omegas, left = _pivot_through(math.pi, dt)
    assert abs(left) < math.radians(0.5)
    assert omegas.max() == pytest.approx(PIVOT_RATE_RADPS)
    alpha = np.diff(omegas, prepend=0.0, append=0.0) / dt  # ends at rest, as the drive stops
    assert np.abs(alpha).max() <= PIVOT_ACCEL_RADPS2 + 1e-9
    assert np.abs(np.diff(alpha)).max() / dt <= PIVOT_JERK_RADPS3 + 1e-6


def test_the_seat_of_a_pivoting_chair_feels_less_than_the_comfort_jerk() -> None:
    """A point r from the axle of a body turning at omega: |j| = r sqrt((alpha' - omega^3)^2
    + 9 omega^2 alpha^2) (transfers.py). A rate-limited omega stepped alpha: 1.3 m/s^3
    at the bariatric chair's seat in the turn-around ride."""
    dt, r = 0.02, 0.5 * WHEELCHAIR_CATALOG["bariatric-22"].caster_offset_m
    for turn in (math.pi, -math.pi / 2, math.radians(5.0)):
        omegas, _ = _pivot_through(turn, dt)
        w = np.concatenate([[0.0], omegas, [0.0]])
        alpha = np.diff(w) / dt
        jerk_ang = np.diff(alpha) / dt
        w_mid, a_mid = w[1:-1], (alpha[1:] + alpha[:-1]) / 2
        seat = r * np.sqrt((jerk_ang - w_mid**3) ** 2 + 9 * w_mid**2 * a_mid**2)
        assert seat.max() < 0.3, f"a {math.degrees(turn):.0f} deg pivot: {seat.max():.2f} m/s^3"


def test_a_heading_within_tolerance_needs_no_pivot() -> None:
    pivot = Pivot()
    assert pivot.step(math.radians(1.0), 0.02) is None
    assert pivot.omega_radps == 0.0
