"""``bench fleet --trace DIR``: what each robot did, once a simulated second, as JSON lines.

A fleet that completes no rides needs evidence, not guesses: each shard appends one
line per robot per ``TRACE_EVERY_S`` to ``DIR/shard-K.jsonl`` (true pose, the pose the
agent believes, ride phase, its order and how far along it is, what its protective
field says and what truly stands ahead of it), and the parent appends the dispatcher's
traffic table and the open rides at every staff check to ``DIR/dispatcher.jsonl``.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any, TextIO

from robot_agent.agent import RobotAgent
from sim.world import World

TRACE_EVERY_S = 1.0  # [s] simulated time between two samples of a robot


class ShardTrace:
    """One shard's robots, sampled into ``folder / f"shard-{index}.jsonl"``."""

    def __init__(self, folder: Path, index: int) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        self._out: TextIO = (folder / f"shard-{index}.jsonl").open("a", encoding="utf-8")
        self._next_s = 0.0

    def sample(self, t_s: float, world: World, agents: list[RobotAgent]) -> None:
        if t_s < self._next_s:
            return
        self._next_s = t_s + TRACE_EVERY_S
        for agent in agents:
            self._out.write(json.dumps(robot_sample(t_s, world, agent)) + "\n")
        self._out.flush()

    def close(self) -> None:
        self._out.close()


def robot_sample(t_s: float, world: World, agent: RobotAgent) -> dict[str, Any]:
    executor = agent.executor
    x, y, yaw = world.robot(agent.robot_id).body.pose
    believed = executor.robot_pose()
    progress = executor.progress()
    guard = executor.context.guard
    ahead = world.nearest_ahead(agent.robot_id, reach_m=2.0)
    return {
        "t": round(t_s, 2),
        "robot": agent.robot_id,
        "pose": [round(x, 2), round(y, 2), round(yaw, 2)],
        "believed": [round(believed.x_m, 2), round(believed.y_m, 2)],
        "phase": executor.phase(),
        "state": executor.state.name,
        "order": None if progress is None else progress.order_id,
        "update": None if progress is None else progress.order_update_id,
        "node": None if progress is None else progress.last_node_index,
        "nodes": None if executor.order is None else len(executor.order.nodes),
        "released": None
        if executor.order is None
        else sum(n.released for n in executor.order.nodes),
        "edge_done_m": None if progress is None else round(progress.edge_distance_done_m, 2),
        "status": None if progress is None else progress.status,
        "field": None if guard is None else guard.mode,
        "clearance_m": None if guard is None else _finite(guard.clearance_m),
        "ahead": None
        if ahead is None
        else [ahead.body_id, round(ahead.x_m, 2), round(ahead.y_m, 2)],
        "connected": agent.client.connected,
    }


def _finite(value: float) -> float | None:
    return round(value, 2) if value < 1e9 else None


class DispatcherTrace:
    """The dispatcher's traffic table and the open rides, into ``dispatcher.jsonl``."""

    def __init__(self, folder: Path) -> None:
        folder.mkdir(parents=True, exist_ok=True)
        self._out: TextIO = (folder / "dispatcher.jsonl").open("a", encoding="utf-8")

    def write(self, clock_s: float, **parts: Any) -> None:
        self._out.write(json.dumps({"t": round(clock_s, 2), **parts}) + "\n")
        self._out.flush()

    def close(self) -> None:
        self._out.close()
