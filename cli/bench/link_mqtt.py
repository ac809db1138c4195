"""``towfleet bench link --transport mqtt``: the VDA 5050 bridge under N robots, as JSON.

The bridge (``server.link.mqtt_bridge``) runs in this process on the machine's
broker with a counting listener; a child process hosts N real ``VdaLinkClient``s
(the agent's VDA 5050 link) with a static robot each, publishing state at
``--state-hz`` (1) and visualization at ``--visualization-hz`` (10), as the
standard's factsheet timing says TowFleet does. It reports messages taken per
second by the bridge against those published, and the latency from the
vehicle's header timestamp to the listener having taken the message (p50, p99),
for states and visualizations. Everything shares one machine (and the broker):
the figures are a lower bound for a dispatcher on its own.
"""

from __future__ import annotations

import asyncio
import multiprocessing as mp
import os
import random
import secrets
import sys
import time
from typing import Any

import numpy as np

from cli.bench.cpu import CpuMeter
from cli.heap import settle_heap
from protocol.agent_link import (
    Event,
    Hello,
    InstantAction,
    Order,
    OrderProgress,
    Pose,
    State,
    Telemetry,
)
from protocol.hospital_map import load_map
from protocol.robot import RobotSpec
from protocol.vda5050.broker import Broker
from protocol.vda5050.topics import VdaNamespace
from server.link.mqtt_bridge import MqttBridge, MqttSettings

CONNECT_TIMEOUT_S = 120.0  # [s] every robot online at the bridge


class _Counting:
    """The bench's listener: counts what the bridge hands the services."""

    def __init__(self) -> None:
        self.states = 0
        self.positions = 0

    async def on_connect(self, robot_id: str, hello: Hello) -> None:
        return None

    async def on_disconnect(self, robot_id: str) -> None:
        return None

    async def on_state(self, robot_id: str, state: State) -> None:
        self.states += 1

    async def on_position(self, robot_id: str, pose: Pose) -> None:
        self.positions += 1

    async def on_event(self, robot_id: str, event: Event) -> None:
        return None

    async def on_telemetry(self, robot_id: str, telemetry: Telemetry) -> None:
        return None


class StaticRobot:
    """A robot standing still (at a spot of its own, ``k``), for the link benchmarks."""

    def __init__(self, robot_id: str, k: int = 0) -> None:
        pose = Pose(x_m=1.0 + 0.01 * k, y_m=2.0, yaw_rad=0.0)
        self.state = State(robot_id=robot_id, pose=pose, mode="idle", battery_soc=0.9)

    def current_state(self) -> State:
        return self.state

    def current_progress(self) -> OrderProgress | None:
        return None

    async def on_order(self, order: Order) -> None:
        return None

    async def on_instant_action(self, action: InstantAction) -> None:
        return None


def _vehicles(url: str, interface: str, ids: range, state_hz: float, vis_hz: float,
              stop: Any) -> None:  # fmt: skip
    """Child process: the VDA 5050 agent links ``b{k}`` for k in ``ids`` until ``stop`` is set."""
    import logging

    from maps import DEMO_HOSPITAL
    from robot_agent.vda5050_client import VdaClientSettings, VdaLinkClient

    logging.getLogger("mqtt").setLevel(logging.ERROR)  # aiomqtt: "pending publish calls" at exit

    async def main() -> None:
        hospital = load_map(DEMO_HOSPITAL)
        settings = VdaClientSettings(namespace=VdaNamespace(interface=interface),
                                     state_rate_hz=state_hz, visualization_rate_hz=vis_hz)  # fmt: skip
        clients = [
            VdaLinkClient(
                Broker.from_url(url),
                f"b{k}",
                StaticRobot(f"b{k}", k),
                hospital=hospital,
                spec=RobotSpec(),
                settings=settings,
            )
            for k in ids
        ]
        settle_heap()  # as ``towfleet agent`` does once started
        # Robots are switched on at different moments: started in the same millisecond, the
        # links' fixed-rate states and visualizations would all fall due together for good.
        rng = random.Random(ids.start)
        runs = [asyncio.create_task(_after(rng.uniform(0.0, 1.0 / state_hz), c.run()))
                for c in clients]  # fmt: skip
        while not stop.is_set():
            await asyncio.sleep(0.2)
        # closing 200 sessions at once races paho's writer callbacks against closed sockets
        asyncio.get_running_loop().set_exception_handler(lambda _loop, _ctx: None)
        for c in clients:
            await c.close()
        await asyncio.gather(*runs, return_exceptions=True)

    asyncio.run(main())


async def _after(delay_s: float, run: Any) -> None:
    await asyncio.sleep(delay_s)
    await run


async def bench_mqtt(*, robots: int, seconds: float, broker_url: str, state_hz: float = 1.0,
                     visualization_hz: float = 10.0, processes: int = 1,
                     broker_pid: int | None = None) -> dict[str, object]:  # fmt: skip
    """``processes`` child processes share the robots (a robot is a machine of its own; one
    Python process holding 200 links measures that process as much as the bridge).

    ``cpu_us_per_message``: CPU time of the bridge's process, the vehicles' and (with
    ``broker_pid``) the broker's over the window, per message the bridge took: the
    figure that compares runs on a loaded machine, where latency does not."""
    interface = f"bench-{secrets.token_hex(3)}"
    listener = _Counting()
    bridge = MqttBridge(listener, MqttSettings(Broker.from_url(broker_url),
                                               VdaNamespace(interface=interface)))  # fmt: skip
    latencies: dict[str, list[float]] = {"state": [], "visualization": []}
    measuring = False

    def probe(topic: str, latency_s: float) -> None:
        if measuring:
            latencies[topic].append(latency_s)

    bridge.latency_probe = probe
    await bridge.start(wait_s=10.0)
    settle_heap()  # as ``towfleet serve`` does once started
    ctx = mp.get_context("spawn")
    stop = ctx.Event()
    shares = [range(k, robots, processes) for k in range(processes)]
    children = [
        ctx.Process(
            target=_vehicles,
            daemon=True,
            args=(broker_url, interface, ids, state_hz, visualization_hz, stop),
        )
        for ids in shares
    ]
    t0 = time.perf_counter()
    for child in children:
        child.start()
    try:
        while len(bridge.connected_robots()) < robots:
            alive = all(child.is_alive() for child in children)
            if time.perf_counter() - t0 > CONNECT_TIMEOUT_S or not alive:
                raise RuntimeError(f"only {len(bridge.connected_robots())} of {robots} online")
            await asyncio.sleep(0.1)
        connect_s = time.perf_counter() - t0
        print(f"bench link mqtt: {robots} robots online in {connect_s:.2f} s", file=sys.stderr)
        await asyncio.sleep(1.0)  # settle: the first states after connecting come in a burst
        pids = {"bridge": [os.getpid()], "vehicles": [c.pid for c in children if c.pid]}
        if broker_pid is not None:
            pids["broker"] = [broker_pid]
        meter = CpuMeter(pids)
        measuring = True
        meter.start()
        s0, p0 = listener.states, listener.positions
        await asyncio.sleep(seconds)
        measuring = False
        states, positions = listener.states - s0, listener.positions - p0
        cpu_s = meter.stop()
    finally:
        stop.set()
        for child in children:
            child.join(timeout=30)
        await bridge.stop()
    return {
        "transport": "mqtt",
        "robots": robots,
        "vehicle_processes": processes,
        "connect_all_s": round(connect_s, 3),
        "states_per_s": round(states / seconds, 1),
        "states_per_s_sent": round(robots * state_hz, 1),
        "visualizations_per_s": round(positions / seconds, 1),
        "visualizations_per_s_sent": round(robots * visualization_hz, 1),
        **_percentiles("state", latencies["state"]),
        **_percentiles("visualization", latencies["visualization"]),
        "cpu_s": cpu_s,
        "cpu_us_per_message": {
            name: round(used * 1e6 / (states + positions), 1) if used is not None else None
            for name, used in cpu_s.items()
            if states + positions
        },
    }


def _percentiles(name: str, values: list[float]) -> dict[str, float | None]:
    ms = np.array(values) * 1000.0
    if not len(ms):
        return {f"{name}_latency_p50_ms": None, f"{name}_latency_p99_ms": None}
    return {
        f"{name}_latency_p50_ms": round(float(np.percentile(ms, 50)), 2),
        f"{name}_latency_p99_ms": round(float(np.percentile(ms, 99)), 2),
    }
