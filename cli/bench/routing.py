"""``towfleet bench routing``: lane-graph build and route-planning milliseconds, as JSON.

Times, on one map (default maps/demo_hospital.yaml): building the lane graph
(``RoutePlanner(map)``, centrelines already sampled), planning every pickup ->
destination pair in towing mode, and planning from random positions near the
lanes to random pickups in "any" mode (what assignment does per idle robot).
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time

import numpy as np

from cli.errors import CliError
from cli.options import add_json, add_map, add_seed
from protocol.hospital_map import HospitalMap, load_map
from routing.planner import RoutePlanner


def configure(parser: argparse.ArgumentParser) -> None:
    add_map(parser)
    parser.add_argument("--builds", type=int, default=5, metavar="N", help="graph builds timed (5)")
    parser.add_argument("--plans", type=int, default=2000, metavar="N", help="plans timed per kind")
    add_seed(parser, what="random positions seed")
    add_json(parser, what="the result (the default output)")
    parser.set_defaults(run=run)


def _percentiles_ms(samples_s: list[float]) -> dict[str, float]:
    ms = np.array(samples_s) * 1000.0
    return {
        "p50_ms": round(float(np.percentile(ms, 50)), 4),
        "p99_ms": round(float(np.percentile(ms, 99)), 4),
    }


def _time_builds(hospital: HospitalMap, n: int) -> list[float]:
    out = []
    for i in range(n):
        t0 = time.perf_counter()
        RoutePlanner(hospital)
        out.append(time.perf_counter() - t0)
        print(f"bench routing: build {i + 1}/{n}: {out[-1] * 1000:.0f} ms", file=sys.stderr)
    return out


def _time_towing(planner: RoutePlanner, pairs: list[tuple[str, str]], n: int) -> list[float]:
    out = []
    for i in range(n):
        start, goal = pairs[i % len(pairs)]
        t0 = time.perf_counter()
        planner.plan(start, goal, mode="towing")
        out.append(time.perf_counter() - t0)
    return out


def _time_from_pose(planner: RoutePlanner, hospital: HospitalMap, n: int, seed: int) -> list[float]:
    rng = np.random.default_rng(seed)
    pickups = [s.name for s in hospital.stations if s.kind == "pickup"] or [
        s.name for s in hospital.stations
    ]
    out = []
    for _ in range(n):
        lane = hospital.lanes[int(rng.integers(len(hospital.lanes)))]
        x, y = lane.centreline[int(rng.integers(len(lane.centreline)))] + rng.normal(0.0, 0.05, 2)
        goal = pickups[int(rng.integers(len(pickups)))]
        t0 = time.perf_counter()
        planner.plan_from_pose(float(x), float(y), goal, mode="any")
        out.append(time.perf_counter() - t0)
    return out


def run(args: argparse.Namespace) -> int:
    if args.builds < 1 or args.plans < 1:
        raise CliError("--builds and --plans must be at least 1")
    hospital = load_map(args.map)
    for lane in hospital.lanes:
        _ = lane.centreline  # sampled once per map by whoever needs it first; not timed here
    builds = _time_builds(hospital, args.builds)
    planner = RoutePlanner(hospital)
    kinds = {s.name: s.kind for s in hospital.stations}
    pairs = [
        (a, b) for a in kinds for b in kinds if kinds[a] == "pickup" and kinds[b] == "destination"
    ]
    if not pairs:
        raise CliError(f"{args.map}: the map needs a pickup and a destination station")
    print(
        f"bench routing: {args.plans} towing plans, {args.plans} plans from a pose", file=sys.stderr
    )
    towing = _time_towing(planner, pairs, args.plans)
    from_pose = _time_from_pose(planner, hospital, args.plans, args.seed)
    result = {
        "map": args.map.name,
        "lanes": len(hospital.lanes),
        "graph_nodes": len(planner.graph.nodes),
        "graph_transfers": planner.graph.transfer_count,
        "build_ms_median": round(statistics.median(builds) * 1000.0, 2),
        "towing": _percentiles_ms(towing),
        "from_pose_any": _percentiles_ms(from_pose),
        "plans_per_s": round(len(towing) / sum(towing), 1),
    }
    print(json.dumps(result))
    return 0
