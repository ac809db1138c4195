"""One process's share of ``bench fleet``: some of the fleet's agents on the floor.

Python runs one thread at a time per process, and a driving robot's stack (render,
vision, control) costs about a tenth of a CPU-second per simulated second, so twenty
of them need both cores: the fleet is split by robot over ``--processes`` shard
processes. Every shard loads the same map into its own ``SimFloor`` and steps it in
lockstep with the others: each waits at a barrier every ``SYNC_PERIOD_S`` of
simulated time, so all robots share one clock (the slowest shard paces the fleet)
on one floor. The floor is one world: at every barrier the shards exchange their
robots' poses, speeds and chairs through shared memory (``harness.fleet.exchange``),
so each shard's world holds the others' robots and chairs as moving obstacles that
its contact monitor checks and its cameras see; the people and parked objects are
scenario-seeded, the same in every shard. ``SYNC_PERIOD_S`` bounds how stale
another shard's robot may be (extrapolated at its speed meanwhile).

Each shard's agents have their own real agent links to the one dispatcher; staff
requests come from the parent process (``cli.bench.fleet``), which reads the shards'
clocks from shared memory.
"""

from __future__ import annotations

import asyncio
import dataclasses
import multiprocessing.synchronize
import sys
import time
import traceback
from collections.abc import Iterator
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass, field
from multiprocessing.sharedctypes import SynchronizedArray
from pathlib import Path
from typing import Any

from harness.fleet.exchange import SLOT, FleetExchange
from harness.fleet.sim_floor import SimFloor
from harness.fleet.trace import ShardTrace
from protocol.geometry import Pose2D
from protocol.hospital_map import load_map
from robot_agent.agent import RobotAgent
from robot_agent.link_client import LinkClientSettings
from robot_agent.mission.settings import MissionSettings
from robot_agent.settings import AgentSettings
from sim.hardware import SimHardware

SYNC_PERIOD_S = 0.1  # [s] simulated time between the shards' lockstep barriers (and exchanges)
PHASE_SAMPLE_S = 0.5  # [s] simulated time between ride-phase samples
BARRIER_TIMEOUT_S = 120.0  # [s] a shard that does not arrive in this long has failed
CONNECT_TIMEOUT_S = 60.0  # [s] for every agent of a shard to hold its link


@dataclass(frozen=True)
class ShardPlan:
    """What one shard process runs (picklable: it crosses to a spawned process)."""

    index: int
    map_path: Path
    seed: int
    camera_hz: float
    sim_seconds: float
    threads: int
    dispatcher_url: str
    robots: tuple[tuple[str, Pose2D, str], ...]  # (robot id, start pose, agent token)
    fleet_ids: tuple[str, ...] = ()  # every robot of the fleet, in exchange slot order
    people: int = 0
    obstacles: int = 0
    protective_field: bool = True  # False: robots drive on into what is in their way
    trace_dir: Path | None = None  # each robot sampled once a second (harness.fleet.trace)


@dataclass(frozen=True)
class ShardSync:
    """Shared between the parent and the shards: the start barrier (shards and the
    parent), the lockstep barrier (shards), each shard's simulated clock, and the
    parent's word that it has read the rides (the agents then close their links: a
    link closed earlier would show its ride stalled)."""

    start: multiprocessing.synchronize.Barrier
    lockstep: multiprocessing.synchronize.Barrier
    clocks_s: SynchronizedArray[Any]
    done: multiprocessing.synchronize.Event
    floor: SynchronizedArray[Any]  # the exchange's two banks of robot slots


def floor_array_size(robots: int) -> int:
    """Doubles the exchange's shared array needs for a fleet of ``robots``."""
    return 2 * SLOT * robots


@dataclass
class ShardResult:
    """A shard's figures, summed over its agents, sent back to the parent."""

    index: int
    robots: int
    sim_s: float
    wall_s: float
    cpu_s: float
    tick_s: float
    frames: int
    connected_at_end: int
    phase_samples: int
    phase_totals: dict[str, int] = field(default_factory=dict)
    driving_total: int = 0
    collisions: list[dict[str, Any]] = field(default_factory=list)
    near_misses: int = 0
    closest_m: float | None = None  # the smallest near-miss clearance
    blocked_s: float = 0.0  # summed over the shard's agents: time held by an obstacle
    blocked_reports: int = 0
    blocked_by: dict[str, int] = field(default_factory=dict)  # ground truth at each report
    emergency_stops: int = 0
    exchanges: int = 0
    error: str = ""


class PhaseCounter:
    """How many robots were in each ride phase (``MissionExecutor.phase``)."""

    def __init__(self) -> None:
        self.samples = 0
        self.totals: dict[str, int] = {}
        self.driving = 0

    def sample(self, agents: list[RobotAgent]) -> None:
        self.samples += 1
        for agent in agents:
            phase = agent.executor.phase()
            self.totals[phase] = self.totals.get(phase, 0) + 1
            self.driving += agent.executor.status().driving


class AgentStepper:
    """Every agent's control tick, on ``threads`` threads: the calling thread and
    ``threads - 1`` workers each take the next agent not yet ticked until none is left,
    so a thread that drew idle robots takes more of them while another runs a camera
    frame. The world is not stepped meanwhile and the event loop is blocked, so no
    order or instant action reaches an executor mid-tick; the events then go out on the
    loop's thread. The OpenCV work (render, BEV, morphology, ArUco) releases the GIL,
    so two threads overlap it; the Python around it takes turns."""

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


def run_shard(plan: ShardPlan, sync: ShardSync, results: Any) -> None:
    """The shard process's entry point: its figures (or its error) go to ``results``."""
    try:
        asyncio.run(_shard(plan, sync, results))
    except BaseException as exc:  # the parent must hear of any end, or it waits forever
        sync.start.abort()
        sync.lockstep.abort()
        detail = "".join(traceback.format_exception_only(exc)).strip()
        print(f"fleet shard {plan.index}:\n{traceback.format_exc()}", file=sys.stderr)
        results.put(ShardResult(plan.index, len(plan.robots), 0, 0, 0, 0, 0, 0, 0, error=detail))


async def _shard(plan: ShardPlan, sync: ShardSync, results: Any) -> None:
    hospital = load_map(plan.map_path)
    floor = SimFloor(
        hospital,
        seed=plan.seed,
        camera_hz=plan.camera_hz,
        speed=0.0,
        people=plan.people,
        obstacles=plan.obstacles,
    )
    agents = [_agent(plan, floor, robot_id, pose, token) for robot_id, pose, token in plan.robots]
    for robot_id, _, _ in plan.robots:  # the floor raster (once) and every camera model
        floor.world.robot(robot_id).camera.renderer()
    for agent in agents:
        agent.start_link()
    try:
        await _wait_connected(agents)
        await asyncio.to_thread(sync.start.wait, BARRIER_TIMEOUT_S)
        results.put(await _drive(plan, sync, floor, agents))
        await asyncio.to_thread(sync.done.wait, BARRIER_TIMEOUT_S)
    finally:
        for agent in agents:
            await agent.close()


def _agent(plan: ShardPlan, floor: SimFloor, robot_id: str, pose: Pose2D, token: str) -> RobotAgent:
    floor.world.add_robot(robot_id, pose)
    agent = RobotAgent(
        robot_id,
        SimHardware(floor.world, robot_id),
        floor.world.hospital,
        floor.world.spec,
        dispatcher_url=plan.dispatcher_url,
        token=token,
        agent=AgentSettings(control_rate_hz=50.0, camera_rate_hz=2.0 * plan.camera_hz),
        link=LinkClientSettings(state_rate_hz=2.0, backoff_max_s=2.0, silence_timeout_s=30.0),
        watchdog_timeout_s=30.0,  # unpaced: a loop pass over N agents is long in wall time
        settings=MissionSettings(protective_field=plan.protective_field),
    )
    floor.attach(agent)
    return agent


async def _wait_connected(agents: list[RobotAgent]) -> None:
    deadline = time.monotonic() + CONNECT_TIMEOUT_S
    while not all(a.client.connected for a in agents):
        if time.monotonic() > deadline:
            missing = [a.robot_id for a in agents if not a.client.connected]
            raise RuntimeError(f"agents {missing} did not connect within {CONNECT_TIMEOUT_S} s")
        await asyncio.sleep(0.2)


async def _drive(
    plan: ShardPlan, sync: ShardSync, floor: SimFloor, agents: list[RobotAgent]
) -> ShardResult:
    phases = PhaseCounter()
    dt = agents[0].executor.context.agent.control_dt_s
    stepper = AgentStepper(agents, plan.threads)
    exchange = FleetExchange(sync.floor, plan.fleet_ids, floor.world, floor.chair_of)
    floor.world.bodies.remote = exchange
    trace = None if plan.trace_dir is None else ShardTrace(plan.trace_dir, plan.index)
    barrier = 0
    await _exchange(exchange, sync, barrier, floor.world.t_s)
    start_sim, start_wall, start_cpu = floor.world.t_s, time.perf_counter(), time.process_time()
    next_sample_s, next_sync_s, tick_s = start_sim, start_sim + SYNC_PERIOD_S, 0.0
    try:
        while floor.world.t_s - start_sim < plan.sim_seconds - 1e-9:
            if floor.world.t_s >= next_sample_s:
                phases.sample(agents)
                next_sample_s += PHASE_SAMPLE_S
            if trace is not None:
                trace.sample(floor.world.t_s - start_sim, floor.world, agents)
            t0 = time.perf_counter()
            stepper.step()
            tick_s += time.perf_counter() - t0
            await floor.advance(dt)
            sync.clocks_s[plan.index] = floor.world.t_s - start_sim
            if floor.world.t_s >= next_sync_s - 1e-9:
                next_sync_s += SYNC_PERIOD_S
                barrier += 1
                await _exchange(exchange, sync, barrier, floor.world.t_s)
    finally:
        stepper.close()
        if trace is not None:
            trace.close()
    contacts = floor.world.bodies.contacts.log
    guards = [a.executor.context.guard for a in agents]
    held = [g for g in guards if g is not None]
    return ShardResult(
        index=plan.index,
        robots=len(agents),
        sim_s=floor.world.t_s - start_sim,
        wall_s=time.perf_counter() - start_wall,
        cpu_s=time.process_time() - start_cpu,
        tick_s=tick_s,
        frames=sum(a.executor.context.hardware.frames_read for a in agents),
        connected_at_end=sum(a.client.connected for a in agents),
        phase_samples=phases.samples,
        phase_totals=phases.totals,
        driving_total=phases.driving,
        collisions=[dataclasses.asdict(c) for c in contacts.collisions],
        near_misses=len(contacts.near_misses),
        closest_m=min((m.clearance_m for m in contacts.near_misses), default=None),
        blocked_s=sum(g.held_total_s for g in held),
        blocked_reports=sum(g.blocked_reports for g in held),
        blocked_by=dict(floor.blocked_by),
        emergency_stops=sum(g.emergencies for g in held),
        exchanges=exchange.exchanges,
    )


async def _exchange(exchange: FleetExchange, sync: ShardSync, barrier: int, t_s: float) -> None:
    """Publish this shard's robots, wait for every shard, read theirs."""
    exchange.publish(barrier, t_s)
    await asyncio.to_thread(sync.lockstep.wait, BARRIER_TIMEOUT_S)
    exchange.collect(barrier)
