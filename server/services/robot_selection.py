"""Which idle robot takes which queued ride. Pure functions: no database, clock or link.

Rides arrive ordered urgent first, then first come first served. Each ride in
turn gets the still-free robot with the shortest lane-route distance to its
pickup among those whose battery covers the whole trip:

    E_need  = e_free * d_pickup + e_tow * d_ride + e_free * d_charger        [Wh]
    soc_need = E_need / C_battery + margin                                   [0..1]

with d_pickup the route from the robot's pose to the pickup, d_ride the towing
route, d_charger the route from the destination to the nearest charger, and
e_free / e_tow the energy per metre unloaded / towing (``protocol.robot.RobotSpec``).
A ride no robot can serve stays queued and does not block the rides behind it.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass

from protocol.robot import RobotSpec


@dataclass(frozen=True, slots=True)
class EnergyModel:
    capacity_wh: float
    free_wh_per_m: float
    towing_wh_per_m: float
    margin_soc: float

    @classmethod
    def from_spec(cls, spec: RobotSpec, *, margin_soc: float) -> EnergyModel:
        return cls(
            capacity_wh=spec.battery_wh,
            free_wh_per_m=spec.battery_wh_per_m,
            towing_wh_per_m=spec.battery_wh_per_m_towing,
            margin_soc=margin_soc,
        )

    def soc_needed(self, *, pickup_m: float, towing_m: float, charger_m: float) -> float:
        """State of charge the trip needs, margin included (equation in the module doc)."""
        energy_wh = self.free_wh_per_m * (pickup_m + charger_m) + self.towing_wh_per_m * towing_m
        return energy_wh / self.capacity_wh + self.margin_soc


@dataclass(frozen=True, slots=True)
class RideNeed:
    """A queued ride as the assigner sees it; distances in metres along lanes."""

    ride_id: int
    pickup: str
    towing_m: float
    charger_m: float


@dataclass(frozen=True, slots=True)
class RobotCandidate:
    """An idle, connected robot; ``distance_to_m`` maps station -> route distance."""

    robot_id: str
    soc: float
    distance_to_m: Mapping[str, float]


@dataclass(frozen=True, slots=True)
class Assignment:
    ride_id: int
    robot_id: str
    pickup_m: float
    soc_needed: float


def best_robot(
    ride: RideNeed, robots: Sequence[RobotCandidate], energy: EnergyModel
) -> Assignment | None:
    """The nearest robot whose battery covers ``ride``; ties go to the fuller battery."""
    best: Assignment | None = None
    best_key: tuple[float, float, str] | None = None
    for robot in robots:
        pickup_m = robot.distance_to_m.get(ride.pickup, math.inf)
        if not math.isfinite(pickup_m):
            continue
        need = energy.soc_needed(
            pickup_m=pickup_m, towing_m=ride.towing_m, charger_m=ride.charger_m
        )
        if robot.soc < need:
            continue
        key = (pickup_m, -robot.soc, robot.robot_id)
        if best_key is None or key < best_key:
            best_key = key
            best = Assignment(ride.ride_id, robot.robot_id, pickup_m, need)
    return best


def plan_assignments(
    rides: Sequence[RideNeed], robots: Sequence[RobotCandidate], energy: EnergyModel
) -> list[Assignment]:
    """Greedy in queue order: each ride takes its best still-free robot, at most one each."""
    free = list(robots)
    plan: list[Assignment] = []
    for ride in rides:
        if not free:
            break
        choice = best_robot(ride, free, energy)
        if choice is None:
            continue
        plan.append(choice)
        free = [r for r in free if r.robot_id != choice.robot_id]
    return plan
