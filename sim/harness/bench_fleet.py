"""``towfleet bench fleet --robots N --sim-seconds S --json``: a whole fleet, live.

A real dispatcher (``towfleet serve`` under uvicorn, a subprocess on loopback,
SQLite in a temporary folder) and N robot agents, each with its full stack
(vision at the camera rate, control, fiducials, mission executor) and its own
real agent link, on ONE shared simulated floor (one ``World``). The agents run
in this process: one asyncio loop for the links, their control ticks on
``--threads`` threads, the loop's own and ``--threads - 1`` workers (``AgentStepper``). Staff (``FleetStaff``) keep a
chair waiting at every pickup whose last chair has left, up to one open ride per
robot, so the robots are kept busy; the JSON says how many drove on average and
how many were in each ride phase. The floor runs unpaced (as fast as the agents
allow), so ``real_time_factor`` says whether this fleet could run in real time on
this machine: simulated seconds per wall second. ``cpu_real_time_factor`` is
simulated seconds per CPU second of this process (the agents), which other work
on the machine does not change.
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
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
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
STAFF_TIMEOUT_S = 60.0  # [s] a dispatcher sharing a loaded machine may answer late
AT_PICKUP = ("queued", "assigned", "to_pickup", "docking")  # the ride's chair waits there
ACTIVE = (*AT_PICKUP, "towing", "undocking", "stalled")  # ride statuses not yet ended


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robots", type=int, default=20, metavar="N")
    parser.add_argument("--sim-seconds", type=float, default=60.0, metavar="S")
    parser.add_argument("--camera-hz", type=float, default=15.0, metavar="HZ")
    parser.add_argument("--map", type=Path, default=DEFAULT_MAP, metavar="FILE")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument(
        "--threads",
        type=int,
        default=2,
        metavar="N",
        help="threads stepping the agents (default 2: the event loop's and one worker; "
        "1: all on the event loop's thread)",
    )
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
    if not 1 <= args.threads <= 16:
        raise CliError(f"--threads: {args.threads} must be in 1..16")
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
    for robot_id in robots:  # the floor raster (once) and every camera model, before timing
        floor.world.robot(robot_id).camera.renderer()
    for agent in agents:
        agent.start_link()
    await _wait_connected(agents)
    staff = httpx.AsyncClient(
        base_url=url,
        headers={"Authorization": f"Bearer {tokens['staff']}"},
        timeout=STAFF_TIMEOUT_S,
    )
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


class FleetStaff:
    """Staff keeping the fleet busy: a chair waiting at every pickup whose last chair has
    left it, and no more open rides than robots (every robot can have one).

    A ride holds its pickup while it is queued, assigned, driving to it or docking, and
    for one more check once it is towing (the towed chair clears the pad first); then
    the next chair may be put there.
    """

    def __init__(
        self,
        staff: httpx.AsyncClient,
        hospital: HospitalMap,
        *,
        robots: int,
        seed: int,
    ) -> None:
        self.staff = staff
        self.pickups = [s.name for s in hospital.stations if s.kind == "pickup"]
        self.destinations = [s.name for s in hospital.stations if s.kind == "destination"]
        self.robots = robots
        self.rng = random.Random(f"fleet:{seed}")
        self.ride_ids: list[str] = []
        self._holding: dict[str, str] = {}  # pickup -> ride id whose chair may still be there
        self._left: set[str] = set()  # rides seen past their pickup once

    async def refill(self) -> None:
        active = await self._active_rides()
        for pickup, ride_id in list(self._holding.items()):
            status = active.get(ride_id)
            if status in AT_PICKUP:
                continue
            if status is not None and ride_id not in self._left:
                self._left.add(ride_id)  # towing: free the pad at the next check
                continue
            del self._holding[pickup]
        for pickup in self.pickups:
            if len(active) >= self.robots or pickup in self._holding:
                continue
            body = {"pickup": pickup, "destination": self.rng.choice(self.destinations)}
            r = await self.staff.post("/api/v1/rides", json=body)
            if r.status_code == 201:
                ride_id = str(r.json()["id"])
                self._holding[pickup] = ride_id
                self.ride_ids.append(ride_id)
                active[ride_id] = "queued"

    async def _active_rides(self) -> dict[str, str]:
        """Ride id -> status of every ride not yet ended (one list request per page)."""
        params: list[tuple[str, str | int | float | bool | None]] = [("status", s) for s in ACTIVE]
        params.append(("limit", 200))
        out: dict[str, str] = {}
        cursor: str | None = None
        while True:
            page = params + ([("cursor", cursor)] if cursor else [])
            r = await self.staff.get("/api/v1/rides", params=page)
            if r.status_code != 200:
                raise CliError(f"listing rides failed: HTTP {r.status_code} {r.text[:200]}")
            body = r.json()
            out.update({str(item["id"]): str(item["status"]) for item in body["items"]})
            cursor = body.get("next_cursor")
            if not cursor:
                return out


class PhaseCounter:
    """How many robots were in each ride phase (``MissionExecutor.work.phase``), on average."""

    def __init__(self) -> None:
        self.samples = 0
        self.totals: dict[str, int] = {}
        self.driving = 0

    def sample(self, agents: list[RobotAgent]) -> None:
        self.samples += 1
        for agent in agents:
            phase = agent.executor.work.phase()
            self.totals[phase] = self.totals.get(phase, 0) + 1
            self.driving += agent.executor.status().driving

    def means(self) -> dict[str, float]:
        n = max(self.samples, 1)
        return {k: round(v / n, 2) for k, v in sorted(self.totals.items())}

    def driving_mean(self) -> float:
        return round(self.driving / max(self.samples, 1), 2)


class AgentStepper:
    """Every agent's control tick, on ``threads`` threads: the calling thread and
    ``threads - 1`` workers each take the next agent not yet ticked until none is left,
    so a thread that drew idle robots takes more of them while another runs a camera
    frame. The world is not stepped meanwhile and the event loop is blocked, so no
    order or instant action reaches an executor mid-tick; the events then go out on the
    loop's thread. The OpenCV work (render, BEV, morphology, ArUco) releases the GIL,
    so two threads use both cores for it; the Python around it takes turns."""

    def __init__(self, agents: list[RobotAgent], threads: int) -> None:
        self.agents = agents
        self.threads = threads
        self._pool = ThreadPoolExecutor(threads - 1, "fleet-agents") if threads > 1 else None

    def step(self) -> None:
        # one iterator shared by the threads: a list iterator's next() is atomic under the GIL
        todo = iter(self.agents)
        pool = self._pool
        helpers = [pool.submit(_step_all, todo) for _ in range(self.threads - 1)] if pool else []
        _step_all(todo)
        for helper in helpers:
            helper.result()
        for agent in self.agents:
            agent.flush_events()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown()


def _step_all(todo: Iterator[RobotAgent]) -> None:
    for agent in todo:
        agent.step()


async def _drive(
    args: argparse.Namespace,
    floor: SimFloor,
    agents: list[RobotAgent],
    staff: httpx.AsyncClient,
    hospital: HospitalMap,
) -> dict[str, object]:
    fleet_staff = FleetStaff(staff, hospital, robots=len(agents), seed=args.seed)
    phases = PhaseCounter()
    dt = agents[0].executor.agent.control_dt_s
    stepper = AgentStepper(agents, args.threads)
    start_sim, start_wall, start_cpu = floor.world.t_s, time.perf_counter(), time.process_time()
    next_check_s, next_sample_s, last_log = 0.0, 0.0, 0.0
    tick_s = 0.0
    try:
        while floor.world.t_s - start_sim < args.sim_seconds:
            if floor.world.t_s >= next_check_s:
                await fleet_staff.refill()
                next_check_s = floor.world.t_s + 2.0
            if floor.world.t_s >= next_sample_s:
                phases.sample(agents)
                next_sample_s = floor.world.t_s + 0.5
            t0 = time.perf_counter()
            stepper.step()
            tick_s += time.perf_counter() - t0
            await floor.advance(dt)
            wall = time.perf_counter() - start_wall
            if wall - last_log > 2.0:
                last_log = wall
                done = floor.world.t_s - start_sim
                print(f"\rfleet: {done:6.1f} / {args.sim_seconds:g} s simulated, "
                      f"rtf {done / wall:.2f}", end="", file=sys.stderr, flush=True)  # fmt: skip
    finally:
        stepper.close()
    wall = time.perf_counter() - start_wall
    cpu = time.process_time() - start_cpu
    sim_s = floor.world.t_s - start_sim
    print(file=sys.stderr)
    frames = sum(_frames(a) for a in agents)
    statuses = await _ride_statuses(staff, fleet_staff.ride_ids)
    return {
        "sim_seconds": round(sim_s, 1),
        "wall_seconds": round(wall, 1),
        "real_time_factor": round(sim_s / wall, 3),
        "agent_threads": args.threads,
        "agents_cpu_s": round(cpu, 1),
        "cpu_real_time_factor": round(sim_s / max(cpu, 1e-9), 3),
        "frames_processed_per_robot_per_sim_s": round(frames / (len(agents) * sim_s), 2),
        "agent_tick_share_of_wall": round(tick_s / wall, 3),
        "rides_requested": len(fleet_staff.ride_ids),
        "robots_driving_mean": phases.driving_mean(),
        "robots_by_phase_mean": phases.means(),
        "ride_statuses": statuses,
        "connected_at_end": sum(a.client.connected for a in agents),
        "load_average_1min": round(os.getloadavg()[0], 2),
        "limited_by": "every agent's camera render + vision + control in this process "
        "(worker threads overlap only the OpenCV work, which releases the GIL); "
        "the dispatcher is a subprocess",
    }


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
