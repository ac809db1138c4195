"""``towfleet bench rides --count N --json``: N seeded random complete rides on the demo map.

Ride i uses seed ``--seed + i``: random robot start (depot or a charger), pickup,
destination, wheelchair model (one the Expander grips), lighting preset, chair
placement and T265 drift all follow from it, so any failure is rerun with
``towfleet simulate --seed S --from P --to D --robot-start R --wheelchair M
--lighting L``. Rides run in ``--workers`` processes. One JSON object on stdout;
a line per ride on stderr.
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import sys
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import get_args

import numpy as np

from cli.errors import CliError
from cli.options import add_json, add_map, add_seed
from harness.rides.chairs import grippable_models
from harness.rides.runner import RideRequest, RideRunner, pick_demo_ride
from protocol.hospital_map import HospitalMap, load_map
from protocol.robot import RobotSpec
from sim.lighting import LightingPreset

PRESETS: tuple[LightingPreset, ...] = get_args(LightingPreset)
FAILURE_FIELDS = (
    "seed", "outcome", "reason", "robot_start", "pickup", "destination", "wheelchair", "lighting"
)  # fmt: skip


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--count", type=int, default=20, metavar="N", help="rides (default 20)")
    add_seed(parser, what="first ride's seed")
    add_map(parser)
    parser.add_argument(
        "--workers",
        type=int,
        default=2,
        metavar="N",
        help="worker processes (default 2, one per core here)",
    )
    parser.add_argument("--camera-hz", type=float, default=15.0, metavar="HZ")
    add_json(parser)
    parser.set_defaults(run=run_bench_rides)  # fmt: skip


def ride_request(hospital: HospitalMap, seed: int, camera_hz: float) -> RideRequest:
    start, pickup, destination = pick_demo_ride(hospital, seed)
    rng = random.Random(f"bench-ride:{seed}")
    return RideRequest(
        pickup=pickup,
        destination=destination,
        robot_start=start,
        wheelchair=rng.choice(grippable_models(RobotSpec())),
        lighting=rng.choice(PRESETS),
        seed=seed,
        camera_hz=camera_hz,
    )


def _one_ride(map_path: str, seed: int, camera_hz: float) -> dict[str, object]:
    hospital = load_map(Path(map_path))
    report = RideRunner(hospital, ride_request(hospital, seed, camera_hz)).run()
    return report.summary()


def run_bench_rides(args: argparse.Namespace) -> int:
    if args.count < 1 or args.workers < 1:
        raise CliError("--count and --workers must be at least 1")
    load_map(args.map)  # a bad map fails here, once, with its message
    seeds = [args.seed + i for i in range(args.count)]
    results: list[dict[str, object]] = []
    start = time.perf_counter()
    with ProcessPoolExecutor(max_workers=args.workers) as pool:
        futures = [pool.submit(_one_ride, str(args.map), s, args.camera_hz) for s in seeds]
        for future in as_completed(futures):
            ride = future.result()
            results.append(ride)
            _log(ride, len(results), args.count)
    results.sort(key=lambda r: _num(r, "seed"))
    summary = summarize(results, wall_s=time.perf_counter() - start, workers=args.workers)
    print(json.dumps(summary) if args.json else json.dumps(summary, indent=2))
    return 0


def _log(ride: dict[str, object], done: int, total: int) -> None:
    print(
        f"[{done}/{total}] seed {ride['seed']}: {ride['robot_start']} -> {ride['pickup']} -> "
        f"{ride['destination']} ({ride['wheelchair']}, {ride['lighting']}): {ride['outcome']} "
        f"stop {ride['stop_error_m']} m, rtf {ride['real_time_factor']}",
        file=sys.stderr,
    )


def _num(ride: dict[str, object], key: str) -> float:
    value = ride[key]
    if not isinstance(value, int | float):
        raise TypeError(f"{key}: expected a number, got {value!r}")
    return float(value)


def summarize(rides: list[dict[str, object]], *, wall_s: float, workers: int) -> dict[str, object]:
    done = [r for r in rides if r["completed"]]
    stops = [_num(r, "stop_error_m") for r in rides if r["stop_error_m"] is not None]
    rms = [_num(r, "cross_track_rms_m") for r in done]
    sim_s = sum(_num(r, "sim_time_s") for r in rides)
    return {
        "rides": len(rides),
        "completed": len(done),
        "success_rate": round(len(done) / len(rides), 4),
        "median_stop_error_m": round(statistics.median(stops), 4) if stops else None,
        "p95_stop_error_m": round(float(np.percentile(stops, 95)), 4) if stops else None,
        "cross_track_rms_m": round(float(np.sqrt(np.mean(np.square(rms)))), 4) if rms else None,
        "docking_attempts_mean": round(
            statistics.mean(_num(r, "docking_attempts") for r in rides), 2
        ),
        "lane_losses": round(sum(_num(r, "lane_losses") for r in rides)),
        "coupling_faults": round(sum(_num(r, "coupling_faults") for r in rides)),
        "collisions": round(sum(_num(r, "collisions") for r in rides)),
        "chairs_outside_capture": sum(1 for r in rides if r["chair_outside_capture"]),
        "stops": round(sum(_num(r, "stops") for r in rides)),
        "stops_confirmed": round(sum(_num(r, "stops_confirmed") for r in rides)),
        "sim_time_s": round(sim_s, 1),
        "wall_time_s": round(wall_s, 1),
        "workers": workers,
        "aggregate_real_time_factor": round(sim_s / max(wall_s, 1e-9), 2),
        "failures": [{k: r[k] for k in FAILURE_FIELDS} for r in rides if not r["completed"]],
    }
