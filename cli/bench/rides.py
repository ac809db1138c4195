"""``towfleet bench rides --count N --json``: N seeded random complete rides on the demo map.

Ride i uses seed ``--seed + i``: random robot start (depot or a charger), pickup,
destination, wheelchair model (one the Expander grips), lighting preset, chair
placement and T265 drift all follow from it, so any failure is rerun with
``towfleet simulate --seed S --from P --to D --robot-start R --wheelchair M
--lighting L``. Rides run in ``--workers`` processes. One JSON object on stdout;
a line per ride on stderr.

``--generated-maps K`` rides on K generated floors instead (``towfleet map generate
--seed M`` for M = ``--seed`` .. ``--seed + K - 1``), ride i on floor i mod K, drawn
from the rides the dispatcher would accept there (``harness.rides.picks``). The
output adds each floor's figures under ``maps``, and every failure names its
``map_seed``: rerun it with ``towfleet map generate --seed M --out floor.yaml`` and
``towfleet simulate --map floor.yaml ...``.

``--paper`` and ``--set FIELD=VALUE`` run every ride with those agent settings, as
``simulate`` does, so a whole benchmark measures one of our additions or the paper's
method as published; the output names them under ``agent``.
"""

from __future__ import annotations

import argparse
import json
import random
import statistics
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor, as_completed
from pathlib import Path
from typing import get_args

import numpy as np

from cli.commands.map import describe, generate_checked, parse_size
from cli.errors import CliError
from cli.options import (
    add_agent_settings,
    add_json,
    add_map,
    add_seed,
    agent_settings,
    parse_sets,
)
from harness.rides.chairs import grippable_models
from harness.rides.picks import NoRoutableRide, pick_routable_ride
from harness.rides.runner import RideRequest, RideRunner, pick_demo_ride, ride_agent_values
from maps import DEMO_HOSPITAL
from maps.generate import DEFAULT_SIZE_M, GenerationFailed, check_size
from maps.tools.mapgen import to_yaml
from protocol.hospital_map import HospitalMap, load_map
from protocol.robot import RobotSpec
from robot_agent.settings import AgentSettings
from sim.lighting import LightingPreset

PRESETS: tuple[LightingPreset, ...] = get_args(LightingPreset)
FAILURE_FIELDS = (
    "seed", "outcome", "reason", "robot_start", "pickup", "destination", "wheelchair", "lighting"
)  # fmt: skip
MAP_FIGURES = ("rides", "completed", "success_rate", "median_stop_error_m", "p95_stop_error_m",
               "cross_track_rms_m", "lane_losses", "coupling_faults", "failures")  # fmt: skip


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
    parser.add_argument(
        "--generated-maps",
        type=int,
        default=None,
        metavar="K",
        help="ride on K generated floors (map seeds --seed .. --seed + K - 1) instead of --map",
    )
    parser.add_argument(
        "--map-size",
        type=parse_size,
        default=DEFAULT_SIZE_M,
        metavar="WxH",
        help="the generated floors' size in metres (default 40x28)",
    )
    add_agent_settings(parser)
    add_json(parser)
    parser.set_defaults(run=run_bench_rides)  # fmt: skip


def ride_request(
    hospital: HospitalMap, seed: int, camera_hz: float, *, generated: bool = False
) -> RideRequest:
    pick = pick_routable_ride if generated else pick_demo_ride
    start, pickup, destination = pick(hospital, seed)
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


def _one_ride(
    map_path: str,
    seed: int,
    camera_hz: float,
    map_seed: int | None = None,
    agent: AgentSettings | None = None,
) -> dict[str, object]:
    hospital = load_map(Path(map_path))
    request = ride_request(hospital, seed, camera_hz, generated=map_seed is not None)
    ride = RideRunner(hospital, request, agent=agent).run().summary()
    return ride if map_seed is None else {"map_seed": map_seed, **ride}


def run_bench_rides(args: argparse.Namespace) -> int:
    if args.count < 1 or args.workers < 1:
        raise CliError("--count and --workers must be at least 1")
    sets = parse_sets(args.sets)
    agent = (
        agent_settings(paper=args.paper, sets=sets, base=ride_agent_values(args.camera_hz))
        if args.paper or sets
        else None
    )
    maps: list[tuple[str, int | None]] = [(str(args.map), None)]
    with tempfile.TemporaryDirectory(prefix="towfleet-bench-") as folder:
        if args.generated_maps is not None:
            maps = generated_floors(args, Path(folder))
        else:
            load_map(args.map)  # a bad map fails here, once, with its message
        rides = [(args.seed + i, *maps[i % len(maps)]) for i in range(args.count)]
        results: list[dict[str, object]] = []
        start = time.perf_counter()
        with ProcessPoolExecutor(max_workers=args.workers) as pool:
            futures = [pool.submit(_one_ride, path, seed, args.camera_hz, map_seed, agent)
                       for seed, path, map_seed in rides]  # fmt: skip
            for future in as_completed(futures):
                ride = future.result()
                results.append(ride)
                _log(ride, len(results), args.count)
    results.sort(key=lambda r: _num(r, "seed"))
    summary = summarize(results, wall_s=time.perf_counter() - start, workers=args.workers)
    summary["agent"] = {"paper": args.paper, "set": sets}  # what ran, beside its figures
    if args.generated_maps is not None:
        summary["maps"] = per_map(results, [m for _, m in maps])
    print(json.dumps(summary) if args.json else json.dumps(summary, indent=2))
    return 0


def generated_floors(args: argparse.Namespace, folder: Path) -> list[tuple[str, int | None]]:
    """``--generated-maps`` floors written to ``folder``: [(path, map seed)]."""
    if args.generated_maps < 1:
        raise CliError("--generated-maps must be at least 1")
    if args.map != DEMO_HOSPITAL:
        raise CliError("--map and --generated-maps exclude each other: choose one")
    try:
        size = check_size(args.map_size)
    except GenerationFailed as exc:
        raise CliError(f"--map-size: {exc}") from None
    floors: list[tuple[str, int | None]] = []
    for map_seed in range(args.seed, args.seed + args.generated_maps):
        try:
            data, hospital, _report = generate_checked(map_seed, size)
        except GenerationFailed as exc:
            raise CliError(f"--generated-maps: {exc}") from None
        try:
            pick_routable_ride(hospital, 0)
        except NoRoutableRide as exc:
            raise CliError(f"--generated-maps: map seed {map_seed}: {exc}") from None
        path = folder / f"generated-{map_seed}.yaml"
        path.write_text(to_yaml(data), encoding="utf-8")
        print(f"map seed {map_seed}: {describe(hospital)}", file=sys.stderr)
        floors.append((str(path), map_seed))
    return floors


def per_map(rides: list[dict[str, object]], map_seeds: list[int | None]) -> list[dict[str, object]]:
    """Each generated floor's own figures (``MAP_FIGURES``), in map-seed order."""
    out = []
    for map_seed in map_seeds:
        mine = [r for r in rides if r["map_seed"] == map_seed]
        if mine:
            figures = summarize(mine, wall_s=1.0, workers=1)
            out.append({"map_seed": map_seed, **{k: figures[k] for k in MAP_FIGURES}})
    return out


def _log(ride: dict[str, object], done: int, total: int) -> None:
    why = "" if ride["completed"] else f" ({ride['reason']})"
    where = f" map seed {ride['map_seed']}:" if "map_seed" in ride else ""
    print(
        f"[{done}/{total}] seed {ride['seed']}:{where} {ride['robot_start']} -> {ride['pickup']} -> "
        f"{ride['destination']} ({ride['wheelchair']}, {ride['lighting']}): {ride['outcome']}"
        f"{why} stop {ride['stop_error_m']} m, cross-track rms {ride['cross_track_rms_m']} m, "
        f"coupling faults {ride['coupling_faults']}, rtf {ride['real_time_factor']}",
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
        "failures": [
            {k: r[k] for k in ("map_seed", *FAILURE_FIELDS) if k in r}
            for r in rides
            if not r["completed"]
        ],
    }
