"""The shared floor: collisions between bodies, people, parked objects, and what the
cameras see of them."""

from __future__ import annotations

import math

import numpy as np
import pytest
from kinematic_world import corridor_map, drive

from protocol.geometry import Pose2D
from protocol.robot import CameraSpec
from sim.camera import CameraRenderer
from sim.contacts import Collision
from sim.depth import DepthSensor
from sim.footprints import PERSON_RADIUS_M, Footprint, clearance_m
from sim.parked import ParkedObject, parked_schedule
from sim.people import WALK_SPEED_MPS, Crowd, Leg
from sim.render.solids import solid_view
from sim.world import World


def test_two_robots_driven_into_each_other_collide_once_with_both_speeds() -> None:
    world = World(corridor_map())
    world.add_robot("a", Pose2D(10.0, 6.0, 0.0))
    world.add_robot("b", Pose2D(12.0, 6.0, math.pi))
    for _ in range(300):  # both drive forward at 0.5 m/s: they meet after about 1.4 m
        for rid in ("a", "b"):
            world.robot(rid).body.command((10.0, 10.0, 10.0, 10.0))
        world.step()
    hits = [e for e in world.drain_events() if isinstance(e, Collision)]
    assert len(hits) == 1
    hit = hits[0]
    assert hit.kind == "robot-robot"
    assert {hit.body_a, hit.body_b} == {"a", "b"}
    assert hit.speed_a_mps == pytest.approx(0.5, abs=0.02)
    assert hit.speed_b_mps == pytest.approx(0.5, abs=0.02)
    assert hit.x_m == pytest.approx(11.0, abs=0.05) and hit.y_m == pytest.approx(6.0, abs=1e-6)
    assert "robot-robot: a at 0.50 m/s" in hit.reason or "robot-robot: b at 0.50 m/s" in hit.reason
    assert world.bodies.contacts.log.by_kind() == {"robot-robot": 1}


def test_robots_passing_half_a_metre_apart_are_a_near_miss_not_a_collision() -> None:
    world = World(corridor_map())
    world.add_robot("a", Pose2D(10.0, 6.0, 0.0))
    world.add_robot("b", Pose2D(13.0, 6.66, math.pi))  # 0.66 m apart, bodies 0.46 m wide
    for _ in range(500):
        for rid in ("a", "b"):
            world.robot(rid).body.command((10.0, 10.0, 10.0, 10.0))
        world.step()
    log = world.bodies.contacts.log
    assert log.collisions == []
    assert len(log.near_misses) == 1
    assert log.near_misses[0].clearance_m == pytest.approx(0.66 - 0.46, abs=0.01)


def test_box_and_circle_clearances() -> None:
    box = Footprint("b", "bed", 0.0, 0.0, 0.0, 1.0, 0.5)
    turned = Footprint("c", "cart", 2.0, 0.0, math.pi / 4, 0.5, 0.5)
    person = Footprint("p", "person", 0.0, 1.0, radius_m=0.3)
    assert clearance_m(box, person) == pytest.approx(0.2)
    assert clearance_m(box, turned) == pytest.approx(2.0 - 1.0 - 0.5 * math.sqrt(2.0))
    assert clearance_m(box, Footprint("d", "cart", 1.2, 0.6, 0.3, 0.3, 0.3)) == 0.0


def test_people_walk_at_their_pace_the_same_for_a_seed() -> None:
    hospital = corridor_map()
    a, b, c = Crowd(hospital, 6, seed=3), Crowd(hospital, 6, seed=3), Crowd(hospital, 6, seed=4)
    speeds: list[float] = []
    for k in range(1, 1201):  # 60 s
        for crowd in (a, b, c):
            crowd.step(k * 0.05, [])
        speeds += [p.footprint().speed_mps for p in a.people]
    assert [f.x_m for f in a.footprints()] == [f.x_m for f in b.footprints()]
    assert [f.x_m for f in a.footprints()] != [f.x_m for f in c.footprints()]
    moving = [s for s in speeds if s > 0.05]
    assert WALK_SPEED_MPS[0] - 1e-6 <= min(moving) and max(moving) <= WALK_SPEED_MPS[1] + 1e-6
    assert len(moving) < len(speeds)  # some stop, cross and wait, or stand in doorways
    assert {p.behaviour for p in a.people} == {"walker", "crosser", "stander"}


def test_a_person_yields_to_a_robot_in_their_way() -> None:
    crowd = Crowd(corridor_map(), 1, seed=0)
    person = crowd.people[0]
    person.x_m, person.y_m = 10.0, 4.0
    person.legs = []
    person.legs.append(Leg(10.0, 8.0, speed_mps=1.0))
    robot = Footprint("r", "robot", 10.0, 6.0, 0.0, 0.28, 0.23)
    for k in range(1, 61):
        crowd.step(k * 0.05, [robot])
    assert clearance_m(person.footprint(), robot) > 0.2
    assert person.y_m < 6.0


def test_parked_objects_are_on_tape_away_from_stations_and_seeded() -> None:
    hospital = corridor_map()
    first = parked_schedule(hospital, 4, seed=1)
    assert first == parked_schedule(hospital, 4, seed=1) != parked_schedule(hospital, 4, seed=2)
    assert [p.kind for p in first] == ["bed", "cart", "bed", "cart"]
    for p in first:
        assert p.t_off_s - p.t_on_s >= 60.0
        assert min(math.hypot(p.x_m - s.pose.x, p.y_m - s.pose.y) for s in hospital.stations) >= 2.0


def test_depth_sees_a_person_ahead_at_the_right_range_within_noise() -> None:
    world = World(corridor_map())
    world.add_robot("r", Pose2D(10.0, 6.0, 0.0))
    crowd = Crowd(world.hospital, 1, seed=0)
    person = crowd.people[0]
    person.x_m, person.y_m = 11.5, 6.0
    person.legs = []
    person.legs.append(Leg(11.5, 6.0, wait_s=1e9))
    world.bodies.crowd = crowd
    sensor: DepthSensor = world.robot("r").depth
    expected = 11.5 - PERSON_RADIUS_M - (10.0 + sensor.spec.mount_x_m)  # 0.94 m ahead of D
    centre = np.abs(sensor.bearings_rad) < math.radians(3.0)
    readings = []
    for _ in range(10):
        world.run(0.04)  # one new frame per read at 30 Hz
        ranges = world.range_profile("r").ranges_m[centre]
        readings.append(ranges[np.isfinite(ranges)])
    got = np.concatenate(readings)
    sigma = sensor.spec.range_sigma_m(expected)
    assert len(got) > 0.8 * 10 * np.count_nonzero(centre)
    assert abs(float(np.median(got)) - expected) < 3 * sigma + expected * 0.01
    far = world.range_profile("r").ranges_m[np.abs(sensor.bearings_rad) > math.radians(35.0)]
    assert np.all(~np.isfinite(far) | (far > 2.0))  # beside the person: nothing near


def test_an_object_over_the_tape_hides_it_from_the_camera() -> None:
    hospital = corridor_map()
    renderer = CameraRenderer(hospital, CameraSpec(), seed=1)
    pose = Pose2D(10.0, 6.0, 0.0)
    tape = np.column_stack([np.linspace(10.55, 11.35, 40), np.full(40, 6.0)])
    cart = ParkedObject("cart-1", "cart", 11.6, 6.0, 0.0, 0.0, 1e9).footprint()  # from 11.15 m
    bare = renderer.render(pose)
    covered = renderer.render(pose, solids=(solid_view(cart),))
    uv = np.round(renderer.project_ground_point(pose, tape)).astype(int)
    red = np.array([30, 30, 200])  # BGR

    def on_tape(frame: np.ndarray) -> np.ndarray:
        px = frame[uv[:, 1], uv[:, 0]].astype(float)
        return np.linalg.norm(px - red, axis=1) < 90

    before, after = on_tape(bare), on_tape(covered)
    assert before.all()
    assert not after[tape[:, 0] > 11.15].any()  # nothing of the tape under the cart
    assert after[tape[:, 0] < 10.65].all()  # the tape in front of it is still seen
    assert np.count_nonzero(tape[:, 0] > 11.15) >= 8


def test_a_robot_camera_frame_carries_the_bodies_in_view() -> None:
    world = World(corridor_map(), camera_hz=10.0)
    world.add_robot("r", Pose2D(10.0, 6.0, 0.0))
    world.add_robot("other", Pose2D(11.3, 6.0, 0.0))
    drive(world, "r", (0.0, 0.0, 0.0), 0.2)
    frame = world.robot("r").camera.read()
    assert frame is not None
    image = frame.image
    centre = image[20:90, 300:340].reshape(-1, 3).astype(float)
    assert np.abs(centre - np.array([70, 66, 60])).max(axis=1).mean() < 25  # the robot's grey


def test_a_bed_due_where_a_robot_stands_is_parked_once_the_robot_has_gone() -> None:
    # a porter does not park a bed on a robot: before, it appeared on it, a "collision"
    # of two bodies at rest (bench fleet, 20 robots, 2 of its 3 collisions)
    world = World(corridor_map())
    world.add_robot("a", Pose2D(10.0, 6.0, 0.0))
    world.bodies.parked = [ParkedObject("bed-1", "bed", 10.5, 6.0, 0.0, 0.5, 60.0)]  # scheduled
    for _ in range(200):  # 2 s: due at 0.5 s, the robot still there
        world.step()
    assert world.bodies.present_parked(world.t_s) == []
    for _ in range(600):  # the robot drives off east at 0.5 m/s, 3 m
        world.robot("a").body.command((10.0, 10.0, 10.0, 10.0))
        world.step()
    for _ in range(100):  # and stands, clear of the spot
        world.robot("a").body.command((0.0, 0.0, 0.0, 0.0))
        world.step()
    assert [f.body_id for f in world.bodies.present_parked(world.t_s)] == ["bed-1"]
    assert world.bodies.contacts.log.collisions == []
