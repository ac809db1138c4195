"""The towed pivot stops for what its flank rangers see (the depth camera looks away).

A ride on the turn-around corridor (``tests/harness/test_ride_arrival.py``): the chair
pivots half a turn on the marked area at x = 18, the robot swinging round the axle
0.64 m ahead of it. Two people stand there, one each side of the tape 0.95 m from
the axle, inside the sweep whichever way the pivot turns, then walk away. Asserted
from the simulated trajectories (ground truth)."""

from __future__ import annotations

import math

import pytest
from mission_kit import CorridorRide

from protocol.geometry import wrap_angle
from robot_agent.hardware import RangerReading
from sim.footprints import clearance_m
from sim.people import Crowd, Leg
from sim.rangers import Rangers
from sim.world import World
from tests.harness.test_ride_arrival import corridor

AREA_X, LANE_Y = 18.0, 6.0
STAND_S = 30.0  # [s] the people stand in the sweep this long, then walk off


def _people(ride: CorridorRide) -> Crowd:
    crowd = Crowd(ride.world.hospital, 2, seed=0, start_s=ride.world.t_s)
    for person, side in zip(crowd.people, (1.0, -1.0), strict=True):
        y = LANE_Y + side * 0.95
        person.x_m, person.y_m = AREA_X, y
        person.legs = [Leg(AREA_X, y, wait_s=STAND_S), Leg(AREA_X, y + side * 3.0, speed_mps=1.0),
                       Leg(AREA_X, y + side * 3.0, wait_s=1e9)]  # fmt: skip
    return crowd


@pytest.mark.slow  # a whole ride with a half turn, about 120 s simulated
def test_a_pivot_holds_for_people_in_its_sweep_and_turns_on_once_they_leave() -> None:
    ride = CorridorRide(seed=3, hospital=corridor())
    world = ride.world
    ride.run_until(lambda: ride.executor.phase() == "towing", max_s=150.0)
    ride.run_until(lambda: world.truth.robot_pose("r1").x_m > AREA_X - 1.5, max_s=60.0)
    crowd = _people(ride)
    world.bodies.crowd = crowd
    still_mid_turn = 0.0  # [s] the robot at rest, half way round
    nearest = math.inf

    def watch() -> bool:
        nonlocal still_mid_turn, nearest
        pose = world.truth.robot_pose("r1")
        turning = 0.3 < abs(wrap_angle(pose.yaw_rad)) < math.pi - 0.3
        if turning and world.truth.motion("r1").speed_mps < 0.005:
            still_mid_turn += world.dt_s
        ours = [f for f in world.own_footprints() if f.owner == "r1"]
        for person in crowd.people:
            for f in ours:
                nearest = min(nearest, clearance_m(f, person.footprint()))
        return ride.executor.phase() not in ("towing", "undocking") or ride.kinds()[-1:] == [
            "completed"
        ]

    ride.run_until(watch, max_s=150.0)
    assert world.bodies.contacts.log.collisions == []
    assert nearest > 0.1, f"{nearest:.3f} m"  # stopped short, not brushed
    assert still_mid_turn > 10.0  # held half way round while they stood there
    kinds = ride.kinds()
    assert "blocked" in kinds and "unblocked" in kinds  # held past the field's 10 s limit
    assert kinds[-1] == "completed"
    assert ride.executor.phase() == "idle"


def test_the_ranger_sees_the_nearest_body_in_its_beam_only() -> None:
    world = World(corridor(), seed=0)
    world.add_robot("r1", corridor().station("depot").pose.pose())  # at (3, 6), facing east
    left, right = world.spec.rangers
    crowd = Crowd(world.hospital, 2, seed=0, start_s=0.0)
    near, aside = crowd.people
    near.x_m, near.y_m = 3.0, 6.0 + 0.23 + 0.8  # 0.8 m off the left flank, on its axis
    aside.x_m, aside.y_m = 4.5, 6.0 + 0.23 + 0.5  # nearer but 72 deg off the axis
    for p in crowd.people:
        p.legs = [Leg(p.x_m, p.y_m, wait_s=1e9)]
    world.bodies.crowd = crowd
    world.step()
    rangers = Rangers((left, right), seed=5)
    readings: list[RangerReading] = []
    for k in range(50):
        readings.append(rangers.read(k * 0.125, (3.0, 6.0, 0.0), "r1", world.floor_bodies))
    lefts = [r.ranges_m[0] for r in readings if math.isfinite(r.ranges_m[0])]
    radius = near.footprint().radius_m
    assert len(lefts) >= 40  # a missed echo now and then (2 %), not often
    assert sum(lefts) / len(lefts) == pytest.approx(0.8 - radius, abs=0.01)
    assert all(math.isinf(r.ranges_m[1]) for r in readings)  # nothing on the right
    assert [r.seq for r in readings] == list(range(1, 51))
