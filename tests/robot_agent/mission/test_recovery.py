"""The lane-loss recovery budget, and the towed chair's pivot at a transfer."""

from __future__ import annotations

import math

import numpy as np
import pytest

from robot_agent.mission.recovery import MAX_RECOVERIES, RecoveryBudget
from robot_agent.mission.transfers import (
    PIVOT_ACCEL_RADPS2,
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


def test_pivot_ramps_to_its_rate_cap_and_stops_within_tolerance() -> None:
    pivot = Pivot()
    dt = 0.02
    omegas = np.array([pivot.step(1.0, dt) for _ in range(100)], dtype=np.float64)
    assert omegas[0] == pytest.approx(PIVOT_ACCEL_RADPS2 * dt)
    assert omegas[-1] == pytest.approx(PIVOT_RATE_RADPS)
    assert float(np.diff(omegas).max()) <= PIVOT_ACCEL_RADPS2 * dt + 1e-12
    assert pivot.step(-1.0, dt) == pytest.approx(PIVOT_RATE_RADPS - PIVOT_ACCEL_RADPS2 * dt)
    assert pivot.step(math.radians(1.0), dt) is None
    assert pivot.omega_radps == 0.0
