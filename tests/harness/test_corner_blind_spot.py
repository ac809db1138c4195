"""A person standing on the tape just past a corner, beside the turn into it.

The demo's shared floor (2026-12-22) had a robot towing a chair round the corner where
the ward's tape (x = 20, running south) turns east into the bundle at y = 17.1 hit a
person standing on the tape 1.1 m past the vertex, at 0.55 m/s without braking: as
the robot enters the corner the person stands 80 degrees to its left, out of the
depth camera's 87 degree view, and the 0.4 m arc swings the robot's flank onto
them. The flank rangers see them; the protective field's corridor bends as tight as
the arc (it was held to 1 m), and a robot held on a tight turn waits for a clear
corridor instead of creeping on. The whole ride on the demo map, ground truth.
"""

from __future__ import annotations

import pytest

from harness.rides.runner import RideRequest, RideRunner
from maps import DEMO_HOSPITAL
from protocol.hospital_map import load_map
from sim.people import Crowd, Leg

PERSON = (21.1, 17.15)  # [m] on the bundle's tape, 1.1 m east of the corner's vertex
STAND_S = 90.0  # [s] from the ride's start; the robot reaches the corner at about 56 s


@pytest.mark.slow  # a whole ride, about 130 s simulated
def test_a_towing_robot_waits_for_a_person_standing_just_past_a_corner() -> None:
    hospital = load_map(DEMO_HOSPITAL)
    request = RideRequest(pickup="ward-a-5", destination="lab-2", robot_start="ward-a-3",
                          wheelchair="transport-compact", seed=0)  # fmt: skip
    runner = RideRunner(hospital, request)
    crowd = Crowd(hospital, 1, seed=0, start_s=0.0)
    person = crowd.people[0]
    x, y = PERSON
    person.x_m, person.y_m = x, y
    person.legs = [Leg(x, y, wait_s=STAND_S), Leg(x, y + 3.0, speed_mps=1.0),
                   Leg(x, y + 3.0, wait_s=1e9)]  # fmt: skip
    runner.world.bodies.crowd = crowd
    report = runner.run()
    assert runner.world.bodies.contacts.log.collisions == []
    assert report.completed, report.reason
    kinds = [e.kind for e in runner.executor.events]
    # held at the corner until the person walked off: long enough to tell the dispatcher
    assert "blocked" in kinds and "unblocked" in kinds
    assert kinds.index("blocked") > kinds.index("docked")  # while towing
