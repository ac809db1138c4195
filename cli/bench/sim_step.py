"""``towfleet bench sim-step``: cost of one simulator step, and a towing ride's real-time factor.

Three timings on one map, each printed in the JSON object:

- ``step_us_p50_standalone``: microseconds per ``World.step`` with ``--robots``
  robots driving curves among parked wheelchairs, no camera;
- ``step_us_p50_towing``: one robot towing a chair it docked onto (the coupling,
  projection and slip bookkeeping on the hot path), no camera;
- ``ride_rtf_camera``: simulated seconds per wall second for that towing ride when
  every step also reads the camera (``SimHardware.read_camera``, frames rendered at
  ``--camera-hz``): the simulator's share of an agent-in-the-loop ride.

Medians are over batches of steps, so a scheduler hiccup on a shared core moves
one batch, not the figure.
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

import numpy as np

from cli.errors import CliError
from cli.options import add_json, add_map
from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap, load_map
from protocol.robot import WHEELCHAIR_CATALOG
from sim.hardware import SimHardware
from sim.towing import towing_allocation
from sim.world import World

BATCHES = 40
MODEL = "standard-18"


def configure(parser: argparse.ArgumentParser) -> None:
    add_map(parser)
    parser.add_argument("--steps", type=int, default=20000, metavar="N",
                        help="timed steps per scenario (default 20000)")  # fmt: skip
    parser.add_argument("--robots", type=int, default=1, metavar="N",
                        help="robots in the standalone scenario (default 1)")  # fmt: skip
    parser.add_argument("--camera-hz", type=float, default=30.0, metavar="HZ",
                        help="camera rate of the ride scenario (default 30)")  # fmt: skip
    parser.add_argument("--ride-s", type=float, default=10.0, metavar="S",
                        help="simulated seconds of the camera ride (default 10)")  # fmt: skip
    add_json(parser)
    parser.set_defaults(run=run_bench_step)


def run_bench_step(args: argparse.Namespace) -> int:
    if args.steps < BATCHES or args.robots < 1 or args.ride_s <= 0:
        raise CliError("--steps must be >= 40, --robots >= 1 and --ride-s > 0")
    hospital = load_map(args.map)
    if len(hospital.stations) < args.robots + 1:
        raise CliError(
            f"--robots {args.robots}: {args.map} has only {len(hospital.stations)} stations"
        )
    print("timing standalone steps ...", file=sys.stderr)
    standalone = _time_steps(_standalone_world(hospital, args.robots), args.steps)
    print("docking and timing towing steps ...", file=sys.stderr)
    towing = _time_steps(_towing_world(hospital, camera_hz=args.camera_hz), args.steps)
    print(f"towing ride with the camera at {args.camera_hz:g} Hz ...", file=sys.stderr)
    rtf, frames = _camera_ride(_towing_world(hospital, camera_hz=args.camera_hz), args.ride_s)
    result = {
        "map": args.map.name,
        "robots": args.robots,
        "step_us_p50_standalone": round(standalone, 2),
        "step_us_p50_standalone_per_robot": round(standalone / args.robots, 2),
        "step_us_p50_towing": round(towing, 2),
        "camera_hz": args.camera_hz,
        "ride_rtf_camera": round(rtf, 2),
        "ride_frames": frames,
    }
    print(json.dumps(result) if args.json else json.dumps(result, indent=2))
    return 0


def _standalone_world(hospital: HospitalMap, robots: int) -> World:
    world = World(hospital)
    for i, station in enumerate(hospital.stations[:robots]):
        world.add_robot(f"r{i}", station.pose.pose())
        hw = SimHardware(world, f"r{i}")
        hw.set_wheel_speeds(world.robot(f"r{i}").body.kinematics.m @ np.array([0.5, 0.05, 0.1]))
    for station in hospital.stations[robots:]:
        world.place_wheelchair(MODEL, station.pose.pose().compose(Pose2D(-2.0, 0.0, 0.0)))
    return world


def _towing_world(hospital: HospitalMap, *, camera_hz: float) -> World:
    """A robot at the first station that reverses onto a chair and tows it in an arc."""
    world = World(hospital, camera_hz=camera_hz)
    pose = hospital.stations[0].pose.pose()
    world.add_robot("r0", pose)
    model = WHEELCHAIR_CATALOG[MODEL]
    mid_x = model.caster_offset_m - model.l_v_m - 0.05  # casters 5 cm behind the stopper
    world.place_wheelchair(MODEL, pose.compose(Pose2D(mid_x - model.caster_offset_m, 0.0, 0.0)))
    hw = SimHardware(world, "r0")
    m = world.robot("r0").body.kinematics.m
    hw.set_wheel_speeds(m @ np.array([-0.1, 0.0, 0.0]))
    while not hw.read_dock().stopper_closed and world.t_s < 5.0:
        world.step()
    hw.set_wheel_speeds(np.zeros(4))
    hw.command_expander("expand")
    threshold = world.spec.dock.load_threshold_n
    while world.t_s < 10.0:
        world.step()
        dock = hw.read_dock()
        if (dock.left_load_n + dock.right_load_n) / 2.0 >= threshold:
            break
    hw.command_expander("hold")
    if world.truth.towed_chair("r0") is None:
        raise CliError(f"the bench robot could not dock: {world.events}")
    hw.set_wheel_speeds(m @ (towing_allocation(model.l_v_m) @ np.array([0.5, 0.05])))
    return world


def _time_steps(world: World, steps: int) -> float:
    """Median microseconds per step over BATCHES batches."""
    per_batch = steps // BATCHES
    times = []
    for _ in range(BATCHES):
        start = time.perf_counter()
        for _ in range(per_batch):
            world.step()
        times.append((time.perf_counter() - start) / per_batch * 1e6)
    return statistics.median(times)


def _camera_ride(world: World, ride_s: float) -> tuple[float, int]:
    hw = SimHardware(world, "r0")
    hw.read_camera()  # builds the renderer and the floor raster outside the timing
    frames = 0
    start = time.perf_counter()
    for _ in range(round(ride_s / world.dt_s)):
        world.step()
        frames += hw.read_camera() is not None
    return ride_s / (time.perf_counter() - start), frames
