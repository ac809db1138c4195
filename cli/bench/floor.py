"""``towfleet bench floor``: what the shared floor and the protective field cost.

Two timings on one map, in the JSON object:

- ``step_us_p50_bare`` and ``step_us_p50_populated``: microseconds per ``World.step``
  with ``--robots`` robots driving and nothing else on the floor, and with
  ``--people`` people and ``--obstacles`` parked objects besides (the people's
  moves, the contact monitor's broad and narrow phase every step); their difference
  per simulated second is the floor's cost;
- ``field_us_p50``: microseconds for one protective-field frame of a robot with a
  person and another robot in view (the depth frame cast from the floor with its
  noise, then ``ProtectiveField.measure``), and what it costs per robot per
  simulated second at the field's rate.

Medians over batches, so one scheduler hiccup on a shared core moves one batch.
"""

from __future__ import annotations

import argparse
import json
import math
import statistics
import time

import numpy as np

from cli.errors import CliError
from cli.options import add_json, add_map, add_seed
from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap, load_map
from robot_agent.control.protective_field import FieldSettings, ProtectiveField
from sim.hardware import SimHardware
from sim.people import Crowd, Leg
from sim.world import World

BATCHES = 20


def configure(parser: argparse.ArgumentParser) -> None:
    add_map(parser)
    add_seed(parser)
    parser.add_argument("--robots", type=int, default=20, metavar="N")
    parser.add_argument("--people", type=int, default=30, metavar="N")
    parser.add_argument("--obstacles", type=int, default=5, metavar="N")
    parser.add_argument("--steps", type=int, default=2000, metavar="N", help="timed steps")
    add_json(parser)
    parser.set_defaults(run=run_bench_floor)


def _world(hospital: HospitalMap, args: argparse.Namespace, populated: bool) -> World:
    world = World(hospital, seed=args.seed)
    lanes = [lane.centreline for lane in hospital.lanes]
    for i in range(args.robots):
        pts = lanes[i % len(lanes)]
        j = (i // len(lanes) * 300 + 150) % max(len(pts) - 10, 1)
        p, q = pts[j], pts[j + 5]
        world.add_robot(f"r{i}", Pose2D(float(p[0]), float(p[1]), math.atan2(*(q - p)[::-1])))
        hw = SimHardware(world, f"r{i}")
        hw.set_wheel_speeds(world.robot(f"r{i}").body.kinematics.m @ np.array([0.5, 0.0, 0.05]))
    if populated:
        world.bodies.populate(people=args.people, obstacles=args.obstacles, seed=args.seed)
    return world


def _time_steps(world: World, steps: int) -> float:
    per_batch = max(steps // BATCHES, 1)
    times = []
    for _ in range(BATCHES):
        start = time.perf_counter()
        for _ in range(per_batch):
            world.step()
        times.append((time.perf_counter() - start) / per_batch * 1e6)
    return statistics.median(times)


def _field_frame_us(hospital: HospitalMap, frames: int) -> tuple[float, float]:
    """One robot on the first lane, a person 1.2 m and a robot 2 m ahead of it."""
    world = World(hospital)
    pts = hospital.lanes[0].centreline
    p, q = pts[len(pts) // 2], pts[len(pts) // 2 + 5]
    yaw = math.atan2(*(q - p)[::-1])
    ahead = np.array([math.cos(yaw), math.sin(yaw)])
    world.add_robot("r", Pose2D(float(p[0]), float(p[1]), yaw))
    other = p + 2.3 * ahead
    world.add_robot("other", Pose2D(float(other[0]), float(other[1]), yaw))
    crowd = Crowd(hospital, 1, seed=0)
    person = crowd.people[0]
    person.x_m, person.y_m = (
        float(v) for v in p + 1.5 * ahead + 0.1 * np.array([-ahead[1], ahead[0]])
    )
    person.legs = [Leg(person.x_m, person.y_m, wait_s=1e9)]
    world.bodies.crowd = crowd
    field = ProtectiveField(world.spec.depth, FieldSettings())
    times, seen = [], []
    for _ in range(frames):
        world.clock.tick()
        world.clock.tick()
        world.clock.tick()  # a new depth frame (30 Hz) every read
        start = time.perf_counter()
        profile = world.range_profile("r")
        seen.append(field.measure(profile, curvature_per_m=0.0, half_width_m=0.33, front_m=0.28))
        times.append((time.perf_counter() - start) * 1e6)
    return statistics.median(times), float(np.median(seen))


def run_bench_floor(args: argparse.Namespace) -> int:
    if args.robots < 1 or args.people < 0 or args.obstacles < 0 or args.steps < BATCHES:
        raise CliError("--robots must be >= 1, --people and --obstacles >= 0, --steps >= 20")
    hospital = load_map(args.map)
    bare = _time_steps(_world(hospital, args, False), args.steps)
    populated_world = _world(hospital, args, True)
    populated = _time_steps(populated_world, args.steps)
    field_us, clearance = _field_frame_us(hospital, 200)
    rate = FieldSettings().rate_hz
    steps_per_s = 1.0 / populated_world.dt_s
    result = {
        "robots": args.robots,
        "people": args.people,
        "obstacles": args.obstacles,
        "step_us_p50_bare": round(bare, 1),
        "step_us_p50_populated": round(populated, 1),
        "floor_cpu_s_per_sim_s": round((populated - bare) * steps_per_s / 1e6, 4),
        "contact_checks": populated_world.bodies.contacts.checks,
        "field_us_p50": round(field_us, 1),
        "field_rate_hz": rate,
        "field_cpu_s_per_robot_per_sim_s": round(field_us * rate / 1e6, 5),
        "field_clearance_to_person_m": round(clearance, 3),
    }
    print(json.dumps(result) if args.json else json.dumps(result, indent=2))
    return 0
