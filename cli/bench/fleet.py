"""``towfleet bench fleet --robots N --sim-seconds S --json``: a whole fleet, live.

A real dispatcher (``towfleet serve`` under uvicorn, a subprocess on loopback,
SQLite in a temporary folder) and N robot agents, each with its full stack
(vision at the camera rate, control, fiducials, mission executor) and its own
real agent link, on one simulated floor. The agents are split by robot over
``--processes`` shard processes (``harness.fleet.shard``: one interpreter
runs one thread at a time, and twenty driving robots need both cores) that step
the floor in lockstep, so every robot shares one simulated clock. Inside a shard
an asyncio loop runs the links and ``--threads`` threads step the agents. Staff in
this process (``FleetStaff``) keep a chair waiting at every pickup whose last chair
has left, up to one open ride per robot, so the robots are kept busy; the JSON says
how many drove on average and how many were in each ride phase. The floor runs
unpaced (as fast as the agents allow), so ``real_time_factor`` says whether this
fleet could run in real time on this machine: simulated seconds per wall second.
``cpu_real_time_factor`` is simulated seconds per CPU second of the shards (the
agents and the floor), which other work on the machine does not change.

The floor is one world (``harness.fleet.exchange``): ``--people`` walk it and
``--obstacles`` beds and carts are parked on its tapes for minutes (both seeded by
``--seed``); every contact of a robot or its chair with anything is a collision,
listed with who, where and the speeds, and a failure: the command then exits 1
after printing its JSON. It reports collisions by kind, near misses (closer than
0.3 m), the time robots were held by obstacles, and rides completed per hour.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import multiprocessing
import os
import queue
import shutil
import socket
import subprocess
import sys
import tempfile
import time
from collections.abc import Iterable
from dataclasses import dataclass
from multiprocessing.context import SpawnProcess
from pathlib import Path
from typing import Any

import httpx

from cli.errors import CliError
from cli.options import add_json, add_map, add_population, add_seed
from harness.fleet.shard import (
    SYNC_PERIOD_S,
    ShardPlan,
    ShardResult,
    ShardSync,
    floor_array_size,
    run_shard,
)
from harness.fleet.staff import FleetStaff
from harness.fleet.start_spots import NoRoomError, start_poses
from harness.fleet.trace import DispatcherTrace
from harness.provisioning import agent_tokens, create_token
from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap, load_map

STAFF_TIMEOUT_S = 60.0  # [s] a dispatcher sharing a loaded machine may answer late
STAFF_CHECK_S = 2.0  # [s] simulated time between the staff's looks at the rides
SHARD_START_S = 180.0  # [s] for the shards to load the map and connect their agents
DISPATCHER_START_S = 180.0  # [s] for the dispatcher to import, migrate and cut its map


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robots", type=int, default=20, metavar="N")
    parser.add_argument("--sim-seconds", type=float, default=60.0, metavar="S")
    parser.add_argument("--camera-hz", type=float, default=15.0, metavar="HZ")
    add_map(parser)
    add_seed(parser)
    parser.add_argument(
        "--processes",
        type=int,
        default=4,
        metavar="N",
        help="shard processes the robots are split over (default 4, two per core: a shard "
        "waiting at the lockstep barrier leaves its core to another)",
    )
    parser.add_argument(
        "--threads",
        type=int,
        default=1,
        metavar="N",
        help="threads stepping each shard's agents (default 1: the shard's event loop's "
        "thread; more overlap only OpenCV's work, which releases the GIL)",
    )
    add_population(parser)
    parser.add_argument(
        "--no-protective-field",
        dest="protective_field",
        action="store_false",
        help="agents do not stop for what their depth camera sees (collisions counted)",
    )
    parser.add_argument(
        "--traffic",
        choices=("on", "off"),
        default="on",
        help="the dispatcher's traffic management (default on here, though the "
        "dispatcher's own default is off: docs/traffic.md); off: every order is released "
        "whole (robots stay physical: they stop for each other or collide)",
    )
    parser.add_argument(
        "--trace",
        type=Path,
        default=None,
        metavar="DIR",
        help="write what every robot did once a simulated second, and the dispatcher's "
        "traffic table at every staff check, as JSON lines into DIR (harness.fleet.trace), "
        "with the dispatcher's log at level info",
    )
    add_json(parser)
    parser.set_defaults(run=run_bench_fleet)


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def start_dispatcher(
    folder: Path, db_url: str, map_path: Path, port: int, *, traffic: bool = True,
    log_level: str = "warning",
) -> subprocess.Popen[bytes]:  # fmt: skip
    env = {**os.environ, "TOWFLEET_ACCESS_LOG": "false", "TOWFLEET_TRAFFIC": str(traffic).lower(),
           "TOWFLEET_DATA_DIR": str(folder), "TOWFLEET_LOG_LEVEL": log_level}  # fmt: skip
    log = (folder / "dispatcher.log").open("ab")
    args = [sys.executable, "-m", "cli.main", "serve", "--port", str(port),
            "--database-url", db_url, "--map", str(map_path)]  # fmt: skip
    proc = subprocess.Popen(args, env=env, stdout=log, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + DISPATCHER_START_S
    while time.monotonic() < deadline:
        try:
            if httpx.get(f"http://127.0.0.1:{port}/healthz", timeout=2).status_code == 200:
                return proc
        except httpx.HTTPError:
            time.sleep(0.3)
    proc.kill()
    raise CliError(f"the dispatcher did not come up: see {folder / 'dispatcher.log'}")


def run_bench_fleet(args: argparse.Namespace) -> int:
    if args.robots < 1 or args.sim_seconds <= 0:
        raise CliError("--robots must be >= 1 and --sim-seconds > 0")
    if not 1 <= args.threads <= 16:
        raise CliError(f"--threads: {args.threads} must be in 1..16")
    if not 1 <= args.processes <= 16:
        raise CliError(f"--processes: {args.processes} must be in 1..16")
    if not 0 <= args.people <= 500:
        raise CliError(f"--people: {args.people} must be in 0..500")
    if not 0 <= args.obstacles <= 100:
        raise CliError(f"--obstacles: {args.obstacles} must be in 0..100")
    hospital = load_map(args.map)
    try:
        poses = start_poses(hospital, args.robots)
    except NoRoomError as exc:
        raise CliError(f"--robots {args.robots}: {exc}") from None
    with tempfile.TemporaryDirectory(prefix="towfleet-fleet-") as tmp:
        folder = Path(tmp)
        db_url = f"sqlite:///{folder / 'fleet.db'}"
        robots = [f"fleet-{i + 1:02d}" for i in range(args.robots)]
        # the first ``tokens create`` migrates the database, the agents' run four at a time
        tokens = {"staff": create_token(db_url, "staff", label="bench-fleet")}
        tokens |= agent_tokens(db_url, robots, label="bench-fleet")
        port = free_port()
        dispatcher = start_dispatcher(
            folder, db_url, args.map, port, traffic=args.traffic == "on",
            log_level="warning" if args.trace is None else "info",
        )  # fmt: skip
        try:
            plans = shard_plans(args, list(zip(robots, poses, strict=True)), tokens, port)
            result = asyncio.run(_fleet(args, hospital, plans, tokens["staff"], port))
        finally:
            dispatcher.terminate()
            dispatcher.wait(timeout=20)
            if args.trace is not None:  # why rides waited: the assigner's and traffic's log
                shutil.copy(folder / "dispatcher.log", args.trace / "dispatcher.log")
    print(json.dumps(result) if args.json else json.dumps(result, indent=2))
    return 1 if result["failures"] else 0


def shard_plans(
    args: argparse.Namespace,
    robots: list[tuple[str, Pose2D]],
    tokens: dict[str, str],
    port: int,
) -> list[ShardPlan]:
    """The robots dealt round-robin over at most ``--processes`` shards."""
    count = min(args.processes, len(robots))
    return [
        ShardPlan(
            index=k,
            map_path=Path(args.map).resolve(),
            seed=args.seed,
            camera_hz=args.camera_hz,
            sim_seconds=args.sim_seconds,
            threads=args.threads,
            dispatcher_url=f"http://127.0.0.1:{port}",
            robots=tuple((rid, pose, tokens[rid]) for rid, pose in robots[k::count]),
            fleet_ids=tuple(rid for rid, _ in robots),
            people=args.people,
            obstacles=args.obstacles,
            protective_field=args.protective_field,
            trace_dir=None if args.trace is None else args.trace.resolve(),
        )
        for k in range(count)
    ]


async def _fleet(
    args: argparse.Namespace,
    hospital: HospitalMap,
    plans: list[ShardPlan],
    staff_token: str,
    port: int,
) -> dict[str, object]:
    ctx = multiprocessing.get_context("spawn")  # a clean interpreter: no inherited loop
    sync = ShardSync(
        ctx.Barrier(len(plans) + 1),
        ctx.Barrier(len(plans)),
        ctx.Array("d", len(plans)),
        ctx.Event(),
        ctx.Array("d", floor_array_size(sum(len(p.robots) for p in plans))),
    )
    results = ctx.Queue()
    procs = [ctx.Process(target=run_shard, args=(p, sync, results), daemon=True) for p in plans]
    for proc in procs:
        proc.start()
    staff = httpx.AsyncClient(
        base_url=f"http://127.0.0.1:{port}",
        headers={"Authorization": f"Bearer {staff_token}"},
        timeout=STAFF_TIMEOUT_S,
    )
    try:
        shards = await _run_shards(args, hospital, sync, results, procs, staff)
        statuses = await _ride_statuses(staff, shards.staff.ride_ids)
        traffic = (await staff.get("/api/v1/traffic")).json()
    finally:
        sync.done.set()
        await staff.aclose()
        for proc in procs:
            proc.join(timeout=20)
            if proc.is_alive():
                proc.kill()
    return fleet_figures(args, shards.results, shards.staff, statuses) | traffic_figures(
        args, traffic, statuses, min(r.sim_s for r in shards.results)
    )


@dataclass(frozen=True)
class _ShardsRun:
    results: list[ShardResult]
    staff: FleetStaff


async def _run_shards(
    args: argparse.Namespace,
    hospital: HospitalMap,
    sync: ShardSync,
    results: Any,
    procs: list[SpawnProcess],
    staff: httpx.AsyncClient,
) -> _ShardsRun:
    """Start the shards together, keep the rides coming by the fleet's clock (the slowest
    shard's), and collect every shard's figures."""
    fleet_staff = FleetStaff(staff, hospital, robots=args.robots, seed=args.seed)
    trace = None if args.trace is None else DispatcherTrace(args.trace)
    await fleet_staff.refill()  # the first rides wait when the clock starts
    try:
        await asyncio.to_thread(sync.start.wait, SHARD_START_S)
    except Exception as exc:  # a broken barrier: a shard failed while starting
        raise CliError(f"a fleet shard did not start: {_first_error(results)}") from exc
    got: list[ShardResult] = []
    next_check_s, start_wall, last_log = STAFF_CHECK_S, time.perf_counter(), 0.0
    while len(got) < len(procs):
        clock_s = min(sync.clocks_s[:])
        if clock_s >= next_check_s and clock_s < args.sim_seconds:
            await fleet_staff.refill()
            next_check_s = clock_s + STAFF_CHECK_S
            if trace is not None:
                await _trace_dispatcher(trace, staff, clock_s)
        got.extend(_drain(results))
        if any(r.error for r in got):
            raise CliError(f"a fleet shard failed: {next(r.error for r in got if r.error)}")
        if len(got) < len(procs) and not any(p.is_alive() for p in procs):
            raise CliError("the fleet shards ended without reporting")
        wall = time.perf_counter() - start_wall
        if wall - last_log > 2.0:
            last_log = wall
            print(f"\rfleet: {clock_s:6.1f} / {args.sim_seconds:g} s simulated, "
                  f"rtf {clock_s / wall:.2f}", end="", file=sys.stderr, flush=True)  # fmt: skip
        await asyncio.sleep(0.05)
    print(file=sys.stderr)
    if trace is not None:
        trace.close()
    return _ShardsRun(sorted(got, key=lambda r: r.index), fleet_staff)


async def _trace_dispatcher(
    trace: DispatcherTrace, staff: httpx.AsyncClient, clock_s: float
) -> None:
    traffic = (await staff.get("/api/v1/traffic")).json()
    robots = (await staff.get("/api/v1/robots")).json()
    rides = (await staff.get("/api/v1/rides", params={"limit": 200})).json()
    open_rides = [
        {k: r.get(k) for k in ("id", "status", "robot_id", "pickup", "destination")}
        for r in rides.get("items", [])
        if r.get("status") not in ("completed", "cancelled", "failed")
    ]
    trace.write(clock_s, traffic=traffic, robots=robots, rides=open_rides)


def _drain(results: Any) -> list[ShardResult]:
    out: list[ShardResult] = []
    while True:
        try:
            out.append(results.get_nowait())
        except queue.Empty:
            return out


def _first_error(results: Any) -> str:
    try:
        result: ShardResult = results.get(timeout=5.0)
    except queue.Empty:
        return "no shard reported (see the lines above)"
    return result.error or "no error reported"


def fleet_figures(
    args: argparse.Namespace,
    shards: list[ShardResult],
    staff: FleetStaff,
    statuses: dict[str, int],
) -> dict[str, object]:
    """The fleet's JSON: the shards' figures summed; the fleet's pace is its slowest shard's."""
    sim_s = min(r.sim_s for r in shards)
    wall = max(r.wall_s for r in shards)
    cpu = sum(r.cpu_s for r in shards)
    robots = sum(r.robots for r in shards)
    phases: dict[str, float] = {}
    for r in shards:  # every shard samples the same clock: its means add up
        for phase, total in r.phase_totals.items():
            phases[phase] = phases.get(phase, 0.0) + total / max(r.phase_samples, 1)
    return {
        "robots": robots,
        "camera_hz": args.camera_hz,
        "sim_seconds": round(sim_s, 1),
        "wall_seconds": round(wall, 1),
        "real_time_factor": round(sim_s / wall, 3),
        "processes": len(shards),
        "agent_threads": args.threads,
        "agents_cpu_s": round(cpu, 1),
        "cpu_real_time_factor": round(sim_s / max(cpu, 1e-9), 3),
        "cpu_s_per_robot_per_sim_s": round(cpu / (robots * sim_s), 4),
        "frames_processed_per_robot_per_sim_s": round(
            sum(r.frames for r in shards) / (robots * sim_s), 2
        ),
        "agent_tick_share_of_wall": round(max(r.tick_s / r.wall_s for r in shards), 3),
        "rides_requested": len(staff.ride_ids),
        "robots_driving_mean": round(
            sum(r.driving_total / max(r.phase_samples, 1) for r in shards), 2
        ),
        "robots_by_phase_mean": {k: round(v, 2) for k, v in sorted(phases.items())},
        "ride_statuses": statuses,
        "connected_at_end": sum(r.connected_at_end for r in shards),
        **floor_figures(args, shards, statuses, sim_s),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "limited_by": "each shard process runs its agents' camera render + vision + "
        "control on one interpreter (threads overlap only OpenCV's work); the shards wait "
        "for the slowest at every lockstep barrier; the dispatcher is a subprocess",
    }


def floor_figures(
    args: argparse.Namespace, shards: list[ShardResult], statuses: dict[str, int], sim_s: float
) -> dict[str, object]:
    """The shared floor's figures: collisions (each one a failure), near misses, time
    held by obstacles, emergency stops, rides per hour."""
    collisions = sorted((c for r in shards for c in r.collisions), key=lambda c: c["t_s"])
    by_kind: dict[str, int] = {}
    for c in collisions:
        by_kind[c["kind"]] = by_kind.get(c["kind"], 0) + 1
    closest = [r.closest_m for r in shards if r.closest_m is not None]
    failures = [
        f"t={c['t_s']:.1f} s {c['kind']}: {c['body_a']} at {c['speed_a_mps']:.2f} m/s and "
        f"{c['body_b']} at {c['speed_b_mps']:.2f} m/s at ({c['x_m']:.1f}, {c['y_m']:.1f})"
        for c in collisions
    ]
    return {
        "people": args.people,
        "obstacles": args.obstacles,
        "protective_field": args.protective_field,
        "sync_period_s": SYNC_PERIOD_S,
        "collisions": len(collisions),
        "collisions_by_kind": by_kind,
        "near_misses": sum(r.near_misses for r in shards),
        "closest_near_miss_m": round(min(closest), 3) if closest else None,
        "time_blocked_s": round(sum(r.blocked_s for r in shards), 1),
        "blocked_reports": sum(r.blocked_reports for r in shards),
        "blocked_by": _summed(r.blocked_by for r in shards),
        "emergency_stops": sum(r.emergency_stops for r in shards),
        "rides_completed": statuses.get("completed", 0),
        "rides_per_hour": round(statuses.get("completed", 0) * 3600.0 / max(sim_s, 1e-9), 1),
        "failures": failures[:50],
    }


def _summed(counts: Iterable[dict[str, int]]) -> dict[str, int]:
    out: dict[str, int] = {}
    for c in counts:
        for k, v in c.items():
            out[k] = out.get(k, 0) + v
    return dict(sorted(out.items()))


def traffic_figures(
    args: argparse.Namespace, traffic: dict[str, Any], statuses: dict[str, int], sim_s: float
) -> dict[str, object]:
    """Rides per hour and what the traffic manager made robots wait (GET /api/v1/traffic).

    Waits are timed by the dispatcher's clock (wall seconds); the fleet's clock runs
    ``real_time_factor`` times faster, so a wait in simulated seconds is about that much
    longer."""
    deadlocks = traffic.get("deadlocks", {"detected": 0, "resolved": 0, "unresolved": 0})
    return {
        "traffic": args.traffic,
        "rides_completed": statuses.get("completed", 0),
        "rides_per_hour": round(statuses.get("completed", 0) * 3600.0 / max(sim_s, 1e-9), 1),
        "reservation_waits": traffic.get("waits_completed", 0),
        "reservation_wait_mean_wall_s": traffic.get("wait_mean_s", 0.0),
        "reservation_wait_p95_wall_s": traffic.get("wait_p95_s", 0.0),
        "robots_waiting_at_end": len(traffic.get("waits", [])),
        "deadlocks_detected": deadlocks["detected"],
        "deadlocks_resolved": deadlocks["resolved"],
        "deadlocks_unresolved": deadlocks["unresolved"],
    }


async def _ride_statuses(staff: httpx.AsyncClient, ride_ids: list[str]) -> dict[str, int]:
    counts: dict[str, int] = {}
    for ride_id in ride_ids:
        r = await staff.get(f"/api/v1/rides/{ride_id}")
        if r.status_code == 200:
            status = str(r.json()["status"])
            counts[status] = counts.get(status, 0) + 1
    return counts
