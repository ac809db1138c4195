"""``towfleet bench fleet --robots N --sim-seconds S --json``: a whole fleet, live.

A real dispatcher (``towfleet serve`` under uvicorn, a subprocess on loopback,
SQLite in a temporary folder) and N robot agents, each with its full stack
(vision at the camera rate, control, fiducials, mission executor) and its own
real agent link, on ONE shared simulated floor (one ``World``). The agents run
in this process on one asyncio loop; the dispatcher has the other core. Staff
requests keep a ride open at every pickup (the demo map has seven, so at most
seven robots tow at once; the others drive to their pickups, to chargers, or idle). The floor runs unpaced (as
fast as the agents allow), so ``real_time_factor`` says whether this fleet
could run in real time on this machine: simulated seconds per wall second.
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import random
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import httpx
import numpy as np

from cli.errors import CliError
from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap
from robot_agent.agent import RobotAgent
from robot_agent.link_client import LinkClientSettings
from robot_agent.settings import AgentSettings
from sim.hardware import SimHardware
from sim.harness.agent_world import SimFloor
from sim.harness.simulate import DEFAULT_MAP, load_hospital

REPO = Path(__file__).resolve().parents[2]
SPACING_M = 3.0  # [m] robots start this far apart along the lanes


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robots", type=int, default=20, metavar="N")
    parser.add_argument("--sim-seconds", type=float, default=60.0, metavar="S")
    parser.add_argument("--camera-hz", type=float, default=15.0, metavar="HZ")
    parser.add_argument("--map", type=Path, default=DEFAULT_MAP, metavar="FILE")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--json", action="store_true", help="one compact JSON line")
    parser.set_defaults(run=run_bench_fleet)


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


def start_poses(hospital: HospitalMap, count: int) -> list[Pose2D]:
    """Spots along the lanes, SPACING_M apart and 1.5 m clear of every station."""
    stations = np.array([[s.pose.x, s.pose.y] for s in hospital.stations]).reshape(-1, 2)
    spots: list[Pose2D] = []
    for lane in hospital.lanes:
        pts = lane.centreline
        step = max(1, round(SPACING_M / 0.01))
        for i in range(step // 2, len(pts) - 1, step):
            p, q = pts[i], pts[min(i + 5, len(pts) - 1)]
            if len(stations) and np.min(np.linalg.norm(stations - p, axis=1)) < 1.5:
                continue
            if any(abs(p[0] - s.x_m) + abs(p[1] - s.y_m) < 1.0 for s in spots):
                continue
            spots.append(Pose2D(float(p[0]), float(p[1]), float(np.arctan2(*(q - p)[::-1]))))
    if len(spots) < count:
        raise CliError(f"--robots {count}: the map has room for {len(spots)} robots")
    return spots[:count]


async def make_tokens(db_url: str, robots: list[str]) -> dict[str, str]:
    """Migrate the dispatcher's database and create staff and agent tokens (as
    ``towfleet tokens create`` does)."""
    from server.db.session import Database
    from server.security import create_token

    db = Database(db_url)
    try:
        await db.migrate()
        out = {}
        async with db.write() as session:
            out["staff"] = (await create_token(session, role="staff"))[1]
            for robot_id in robots:
                out[robot_id] = (await create_token(session, role="agent", robot_id=robot_id))[1]
        return out
    finally:
        await db.dispose()


def start_dispatcher(
    folder: Path, db_url: str, map_path: Path, port: int
) -> subprocess.Popen[bytes]:
    env = {**os.environ, "PYTHONPATH": str(REPO), "TOWFLEET_ACCESS_LOG": "false",
           "TOWFLEET_DATA_DIR": str(folder), "TOWFLEET_LOG_LEVEL": "warning"}  # fmt: skip
    log = (folder / "dispatcher.log").open("ab")
    args = [sys.executable, "-m", "cli.main", "serve", "--port", str(port),
            "--database-url", db_url, "--map", str(map_path)]  # fmt: skip
    proc = subprocess.Popen(args, env=env, cwd=REPO, stdout=log, stderr=subprocess.STDOUT)
    deadline = time.monotonic() + 60.0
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
    hospital = load_hospital(args.map)
    poses = start_poses(hospital, args.robots)
    with tempfile.TemporaryDirectory(prefix="towfleet-fleet-") as tmp:
        folder = Path(tmp)
        db_url = f"sqlite:///{folder / 'fleet.db'}"
        robots = [f"fleet-{i + 1:02d}" for i in range(args.robots)]
        tokens = asyncio.run(make_tokens(db_url, robots))
        port = free_port()
        dispatcher = start_dispatcher(folder, db_url, args.map, port)
        try:
            result = asyncio.run(_fleet(args, hospital, poses, robots, tokens, port))
        finally:
            dispatcher.terminate()
            dispatcher.wait(timeout=20)
    print(json.dumps(result) if args.json else json.dumps(result, indent=2))
    return 0


async def _fleet(
    args: argparse.Namespace,
    hospital: HospitalMap,
    poses: list[Pose2D],
    robots: list[str],
    tokens: dict[str, str],
    port: int,
) -> dict[str, object]:
    url = f"http://127.0.0.1:{port}"
    floor = SimFloor(hospital, seed=args.seed, camera_hz=args.camera_hz, speed=0.0)
    agents = []
    for robot_id, pose in zip(robots, poses, strict=True):
        floor.world.add_robot(robot_id, pose)
        agent = RobotAgent(
            robot_id,
            SimHardware(floor.world, robot_id),
            hospital,
            floor.world.spec,
            dispatcher_url=url,
            token=tokens[robot_id],
            agent=AgentSettings(control_rate_hz=50.0, camera_rate_hz=2.0 * args.camera_hz),
            link=LinkClientSettings(state_rate_hz=2.0, backoff_max_s=2.0, silence_timeout_s=30.0),
            watchdog_timeout_s=30.0,  # unpaced: a loop pass over N agents is long in wall time
        )
        floor.attach(agent)
        agents.append(agent)
    floor.world.robot(robots[0]).camera.renderer()  # the floor raster, once, before timing
    for agent in agents:
        agent.start_link()
    await _wait_connected(agents)
    staff = httpx.AsyncClient(base_url=url, headers={"Authorization": f"Bearer {tokens['staff']}"})
    try:
        stats = await _drive(args, floor, agents, staff, hospital)
    finally:
        await staff.aclose()
        for agent in agents:
            await agent.close()
    return {"robots": len(agents), "camera_hz": args.camera_hz, **stats}


async def _wait_connected(agents: list[RobotAgent]) -> None:
    deadline = time.monotonic() + 60.0
    while not all(a.client.connected for a in agents):
        if time.monotonic() > deadline:
            raise CliError("not every agent connected to the dispatcher within 60 s")
        await asyncio.sleep(0.2)


async def _drive(
    args: argparse.Namespace,
    floor: SimFloor,
    agents: list[RobotAgent],
    staff: httpx.AsyncClient,
    hospital: HospitalMap,
) -> dict[str, object]:
    rng = random.Random(f"fleet:{args.seed}")
    pickups = [s.name for s in hospital.stations if s.kind == "pickup"]
    destinations = [s.name for s in hospital.stations if s.kind == "destination"]
    ride_ids: list[str] = []
    open_at: dict[str, str] = {}  # pickup -> ride id still open there
    dt = agents[0].executor.agent.control_dt_s
    start_sim, start_wall = floor.world.t_s, time.perf_counter()
    next_check_s, last_log = 0.0, 0.0
    tick_s = 0.0
    driving_samples: list[int] = []
    while floor.world.t_s - start_sim < args.sim_seconds:
        if floor.world.t_s >= next_check_s:
            # keep a ride open at every pickup (at most one robot per two, at least one)
            await _refill(staff, open_at, ride_ids, pickups, destinations, rng, len(agents))
            driving_samples.append(sum(a.executor.status().driving for a in agents))
            next_check_s = floor.world.t_s + 2.0
        t0 = time.perf_counter()
        for agent in agents:
            agent.tick()
        tick_s += time.perf_counter() - t0
        await floor.advance(dt)
        wall = time.perf_counter() - start_wall
        if wall - last_log > 2.0:
            last_log = wall
            done = floor.world.t_s - start_sim
            print(f"\rfleet: {done:6.1f} / {args.sim_seconds:g} s simulated, "
                  f"rtf {done / wall:.2f}", end="", file=sys.stderr, flush=True)  # fmt: skip
    wall = time.perf_counter() - start_wall
    sim_s = floor.world.t_s - start_sim
    print(file=sys.stderr)
    frames = sum(_frames(a) for a in agents)
    statuses = await _ride_statuses(staff, ride_ids)
    return {
        "sim_seconds": round(sim_s, 1),
        "wall_seconds": round(wall, 1),
        "real_time_factor": round(sim_s / wall, 3),
        "frames_processed_per_robot_per_sim_s": round(frames / (len(agents) * sim_s), 2),
        "agent_tick_share_of_wall": round(tick_s / wall, 3),
        "rides_requested": len(ride_ids),
        "robots_driving_mean": round(float(np.mean(driving_samples)), 1)
        if driving_samples
        else 0.0,
        "ride_statuses": statuses,
        "connected_at_end": sum(a.client.connected for a in agents),
        "limited_by": "one core runs every agent's camera render + vision + control (GIL); "
        "the dispatcher has the other",
    }


async def _refill(
    staff: httpx.AsyncClient,
    open_at: dict[str, str],
    ride_ids: list[str],
    pickups: list[str],
    destinations: list[str],
    rng: random.Random,
    robots: int,
) -> None:
    for pickup, ride_id in list(open_at.items()):
        r = await staff.get(f"/api/v1/rides/{ride_id}")
        if r.status_code == 200 and r.json()["status"] in ("completed", "failed", "cancelled"):
            del open_at[pickup]
    limit = min(len(pickups), max(1, robots))
    for pickup in pickups:
        if len(open_at) >= limit or pickup in open_at:
            continue
        body = {"pickup": pickup, "destination": rng.choice(destinations)}
        r = await staff.post("/api/v1/rides", json=body)
        if r.status_code == 201:
            open_at[pickup] = str(r.json()["id"])
            ride_ids.append(open_at[pickup])


def _frames(agent: RobotAgent) -> int:
    return agent.executor.hw.frames_read


async def _ride_statuses(staff: httpx.AsyncClient, ride_ids: list[str]) -> dict[str, int]:
    counts: dict[str, int] = {}
    for ride_id in ride_ids:
        r = await staff.get(f"/api/v1/rides/{ride_id}")
        if r.status_code == 200:
            status = str(r.json()["status"])
            counts[status] = counts.get(status, 0) + 1
    return counts
