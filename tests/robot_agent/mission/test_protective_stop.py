"""The protective field on a ride: a person stepping in front of a towing robot, a bed
parked on the tape. Asserted from the simulated trajectories (ground truth)."""

from __future__ import annotations

import math

import pytest
from mission_kit import CorridorRide

from robot_agent.control.protective_field import FieldSettings, comfort_stop_distance_m
from robot_agent.mission.field_guard import TYRE_M
from robot_agent.mission.states import MissionState
from robot_agent.settings import AgentSettings
from sim.footprints import Footprint, clearance_m
from sim.parked import ParkedObject
from sim.people import Crowd, Leg


class Recorder:
    """Speed, position and the nearest clearance to a body, every control tick."""

    def __init__(self, ride: CorridorRide) -> None:
        self.ride = ride
        self.speeds: list[float] = []
        self.times: list[float] = []
        self.xs: list[float] = []  # the robot centre's true x
        self.in_field: list[bool] = []  # the body overlaps the path the robot sweeps
        self.min_clearance_m = math.inf

    def sample(self, body: Footprint | None) -> None:
        world = self.ride.world
        self.speeds.append(world.truth.motion("r1").speed_mps)
        self.times.append(world.t_s)
        pose = world.truth.robot_pose("r1")
        self.xs.append(pose.x_m)
        inside = body is not None and abs(body.y_m - pose.y_m) < SWEPT_HALF_M + body.bound_m
        self.in_field.append(inside)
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


# half the path a towed standard-18 sweeps: its main wheels (0.58 m track, tyres 4 cm
# beyond) are wider than the robot
SWEPT_HALF_M = 0.58 / 2 + TYRE_M


def stop_after_entering(rec: Recorder) -> tuple[float, float]:
    """(speed when the body first stood in the path the robot sweeps, distance the
    robot drove from then until it stood), from the true trajectory."""
    k = rec.in_field.index(True)
    rest = next(i for i in range(k, len(rec.speeds)) if rec.speeds[i] < 0.005)
    return rec.speeds[k], abs(rec.xs[rest] - rec.xs[k])


@pytest.mark.slow  # a whole ride, about 100 s simulated
@pytest.mark.parametrize(("ahead_m", "hard"), [(2.0, False), (1.6, True)])
def test_a_person_stepping_in_front_of_a_towing_robot_is_not_hit(
    ahead_m: float, hard: bool
) -> None:
    """``ahead_m``: where the person steps onto the tape, ahead of the robot's centre;
    1.6 m leaves too little for a comfort stop once they are in the way."""
    ride = CorridorRide(seed=11, protective_field=True)
    ride.run_until(lambda: ride.executor.phase() == "towing", max_s=150.0)
    ride.run_until(lambda: ride.world.truth.motion("r1").speed_mps > 0.55, max_s=30.0)
    x_robot = ride.world.truth.robot_pose("r1").x_m  # towing west, front at x - 0.28
    crowd = Crowd(ride.world.hospital, 1, seed=0, start_s=ride.world.t_s)
    person = crowd.people[0]
    x = x_robot - ahead_m
    person.x_m, person.y_m = x, 7.6
    # steps onto the tape ahead of the robot, stands there 6 s, walks on
    person.legs = [Leg(x, 6.0, speed_mps=1.2), Leg(x, 6.0, wait_s=6.0),
                   Leg(x, 3.8, speed_mps=1.2), Leg(x, 3.8, wait_s=1e9)]  # fmt: skip
    ride.world.bodies.crowd = crowd
    rec = Recorder(ride)
    ride.run_until(lambda: rec.sample(person.footprint()) or person.y_m < 4.0, max_s=20.0)
    stopped = min(rec.speeds)
    ride.run_until(lambda: ride.executor.state is MissionState.FINISHED, max_s=120.0)
    assert ride.world.bodies.contacts.log.collisions == []
    assert stopped < 0.01  # it stopped for the person standing on the tape
    assert rec.min_clearance_m > 0.1
    kinds = ride.kinds()
    s = FieldSettings()
    speed, driven = stop_after_entering(rec)
    assert speed > 0.5  # the person stepped in front of a robot towing at speed
    # one depth frame late at most (0.1 s), plus the depth latency, driven blind
    blind = speed * (1.0 / s.rate_hz + s.reaction_s)
    assert ("emergency_stop" in kinds) is hard
    if hard:
        assert rec.max_decel_mps2() <= s.emergency_decel_mps2 + 0.3
        limit = comfort_stop_distance_m(speed, s.emergency_decel_mps2, s.emergency_jerk_mps3)
    else:
        assert rec.max_decel_mps2() <= 0.5 + 0.1  # the comfort limit
        agent = AgentSettings()
        limit = comfort_stop_distance_m(speed, agent.accel_long_max_mps2, agent.jerk_max_mps3)
    # from the moment the person stood in its path: no farther than its S-curve stop
    assert driven <= limit + blind + 0.02, f"{driven:.3f} m driven from {speed:.2f} m/s"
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
    assert blocked.obstacle_at is not None  # where it saw the bed: on its near face
    assert blocked.obstacle_at[0] == pytest.approx(bed.x_m - 1.05, abs=0.05)
    assert abs(blocked.obstacle_at[1] - bed.y_m) < 0.48
    ride.run_until(lambda: "unblocked" in ride.kinds(), max_s=5.0)
    assert ride.world.t_s == pytest.approx(25.0 + 1.0, abs=0.3)  # removed, then a 1 s settle
    ride.run_until(lambda: "docked" in ride.kinds(), max_s=120.0)
    assert ride.world.bodies.contacts.log.collisions == []
