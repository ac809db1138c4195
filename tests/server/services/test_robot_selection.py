"""Which robot takes which ride: the pure allocation functions."""

from __future__ import annotations

import math

import pytest

from protocol.robot import RobotSpec
from server.services.robot_selection import (
    EnergyModel,
    RideNeed,
    RobotCandidate,
    best_robot,
    plan_assignments,
)

ENERGY = EnergyModel(capacity_wh=240.0, free_wh_per_m=0.5, towing_wh_per_m=1.1, margin_soc=0.1)


def test_soc_needed_adds_the_three_legs_and_the_margin() -> None:
    # 0.5 Wh/m * (40 + 20) m + 1.1 Wh/m * 100 m = 140 Wh = 0.5833 of 240 Wh; + 0.1 margin
    need = ENERGY.soc_needed(pickup_m=40.0, towing_m=100.0, charger_m=20.0)
    assert need == pytest.approx(140.0 / 240.0 + 0.1)


def test_the_energy_model_comes_from_the_robot_description() -> None:
    spec = RobotSpec.model_validate({})
    model = EnergyModel.from_spec(spec, margin_soc=0.05)
    assert model.capacity_wh == spec.battery_wh
    assert model.towing_wh_per_m == spec.battery_wh_per_m_towing


def test_the_nearest_robot_with_enough_battery_wins() -> None:
    ride = RideNeed(1, "Lobby", towing_m=100.0, charger_m=20.0)
    near_but_flat = RobotCandidate("a", soc=0.5, distance_to_m={"Lobby": 5.0})
    far = RobotCandidate("b", soc=0.9, distance_to_m={"Lobby": 60.0})
    nearer = RobotCandidate("c", soc=0.9, distance_to_m={"Lobby": 30.0})
    choice = best_robot(ride, [near_but_flat, far, nearer], ENERGY)
    assert choice is not None and choice.robot_id == "c"
    assert choice.pickup_m == 30.0
    # "a" needs 0.5*(5+20)/240 + 1.1*100/240 + 0.1 = 0.610 > 0.5
    assert ENERGY.soc_needed(pickup_m=5.0, towing_m=100.0, charger_m=20.0) == pytest.approx(
        0.6104, abs=1e-4
    )


def test_an_unreachable_pickup_or_no_battery_leaves_the_ride_unassigned() -> None:
    ride = RideNeed(1, "Lobby", towing_m=300.0, charger_m=50.0)
    robots = [
        RobotCandidate("a", soc=1.0, distance_to_m={"Lobby": math.inf}),
        RobotCandidate("b", soc=0.3, distance_to_m={"Lobby": 1.0}),
    ]
    assert best_robot(ride, robots, ENERGY) is None


def test_rides_take_robots_in_queue_order_and_never_share_one() -> None:
    rides = [RideNeed(i, "Lobby", towing_m=10.0, charger_m=5.0) for i in (7, 3, 9)]
    robots = [
        RobotCandidate("x", soc=0.9, distance_to_m={"Lobby": 2.0}),
        RobotCandidate("y", soc=0.9, distance_to_m={"Lobby": 8.0}),
    ]
    plan = plan_assignments(rides, robots, ENERGY)
    assert [(a.ride_id, a.robot_id) for a in plan] == [(7, "x"), (3, "y")]


def test_a_ride_no_robot_can_serve_does_not_block_the_ones_behind_it() -> None:
    rides = [RideNeed(1, "Far Ward", 400.0, 10.0), RideNeed(2, "Lobby", 10.0, 5.0)]
    robots = [RobotCandidate("x", soc=0.6, distance_to_m={"Far Ward": 50.0, "Lobby": 3.0})]
    assert [(a.ride_id, a.robot_id) for a in plan_assignments(rides, robots, ENERGY)] == [(2, "x")]
