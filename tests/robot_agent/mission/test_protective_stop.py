"""The protective field on a ride: a person stepping in front of a towing robot, a bed
parked on the tape. Asserted from the simulated trajectories (ground truth)."""

from __future__ import annotations

import math

import pytest
from mission_kit import CorridorRide

from robot_agent.mission.states import MissionState
from sim.footprints import Footprint, clearance_m
from sim.parked import ParkedObject
from sim.people import Crowd, Leg


class Recorder:
    """Speed, acceleration and the nearest clearance to a body, every control tick."""

    def __init__(self, ride: CorridorRide) -> None:
        self.ride = ride
        self.speeds: list[float] = []
        self.times: list[float] = []
        self.min_clearance_m = math.inf

    def sample(self, body: Footprint | None) -> None:
        world = self.ride.world
        self.speeds.append(world.truth.motion("r1").speed_mps)
        self.times.append(world.t_s)
        if body is not None:
            robot = next(f for f in world.own_footprints() if f.body_id == "r1")
            chairs = [f for f in world.own_footprints() if f.kind == "chair"]
            for f in (robot, *chairs):
                self.min_clearance_m = min(self.min_clearance_m, clearance_m(f, body))

    def max_decel_mps2(self, window: int = 10) -> float:
        """The steepest speed drop over ``window`` ticks (0.2 s), smoothing the motors' lag."""
        best = 0.0
        for i in range(window, len(self.speeds)):
            dt = self.times[i] - self.times[i - window]
            best = max(best, (self.speeds[i - window] - self.speeds[i]) / dt)
        return best


@pytest.mark.slow  # a whole ride, about 100 s simulated
def test_a_person_stepping_in_front_of_a_towing_robot_is_not_hit() -> None:
    ride = CorridorRide(seed=11, protective_field=True)
    ride.run_until(lambda: ride.executor.phase() == "towing", max_s=150.0)
    ride.run_until(lambda: ride.world.truth.motion("r1").speed_mps > 0.55, max_s=30.0)
    x_robot = ride.world.truth.robot_pose("r1").x_m  # towing west, front at x - 0.28
    crowd = Crowd(ride.world.hospital, 1, seed=0, start_s=ride.world.t_s)
    person = crowd.people[0]
    person.x_m, person.y_m = x_robot - 2.0, 7.6
    # steps onto the tape 1.7 m ahead of the robot's front, stands there 6 s, walks on
    person.legs = [Leg(x_robot - 2.0, 6.0, speed_mps=1.2), Leg(x_robot - 2.0, 6.0, wait_s=6.0),
                   Leg(x_robot - 2.0, 3.8, speed_mps=1.2), Leg(x_robot - 2.0, 3.8, wait_s=1e9)]  # fmt: skip
    ride.world.bodies.crowd = crowd
    rec = Recorder(ride)
    ride.run_until(lambda: rec.sample(person.footprint()) or person.y_m < 4.0, max_s=20.0)
    stopped = min(rec.speeds)
    ride.run_until(lambda: ride.executor.state is MissionState.FINISHED, max_s=120.0)
    assert ride.world.bodies.contacts.log.collisions == []
    assert stopped < 0.01  # it stopped for the person standing on the tape
    assert rec.min_clearance_m > 0.1
    kinds = ride.kinds()
    if "emergency_stop" in kinds:
        assert rec.max_decel_mps2() <= 2.5 + 0.3
    else:
        assert rec.max_decel_mps2() <= 0.5 + 0.1  # the comfort limit
    assert "blocked" not in kinds  # 6 s is shorter than the 10 s limit
    assert kinds[-1] == "completed"


def test_a_bed_on_the_tape_stops_the_robot_which_reports_blocked_and_resumes() -> None:
    ride = CorridorRide(seed=12, protective_field=True)
    bed = ParkedObject("bed-1", "bed", 7.0, 6.0, 0.0, 0.0, 25.0)  # on the way to the pickup
    ride.world.bodies.park(bed)
    rec = Recorder(ride)
    ride.run_until(lambda: rec.sample(bed.footprint()) or ride.world.t_s > 24.0, max_s=30.0)
    held_at = ride.world.truth.robot_pose("r1").x_m
    front_gap = bed.x_m - 1.05 - (held_at + 0.28)
    assert rec.speeds[-1] < 0.005
    assert 0.12 < front_gap < 0.6
    assert rec.min_clearance_m > 0.1
    events = ride.executor.events
    blocked = next(e for e in events if e.kind == "blocked")
    assert blocked.obstacle == "object"
    assert blocked.blocked_for_s == pytest.approx(10.0, abs=0.2)
    assert "blocked by" in (blocked.reason or "")
    ride.run_until(lambda: "unblocked" in ride.kinds(), max_s=5.0)
    assert ride.world.t_s == pytest.approx(25.0 + 1.0, abs=0.3)  # removed, then a 1 s settle
    ride.run_until(lambda: "docked" in ride.kinds(), max_s=120.0)
    assert ride.world.bodies.contacts.log.collisions == []
