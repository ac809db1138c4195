"""Scripted robots walking the lanes under traffic management: the traffic tests' helpers."""

from __future__ import annotations

import asyncio
from collections.abc import Callable

from server_kit import Kit

from harness.scripted_robot import Script, ScriptedRobot
from protocol.agent_link import Order
from server.services.order_tracking import new_order_id, return_order

TIME_SCALE = 8.0  # walking the lanes at 4.8 m/s of wall clock


def walking() -> Script:
    return Script(step_s=None, time_scale=TIME_SCALE)


async def send_home(kit: Kit, robot: ScriptedRobot, station: str) -> Order:
    """A return order from where the robot stands to ``station``, through the traffic manager."""
    floor = kit.dispatcher.floor
    route = floor.route_from_pose(robot.pose.x_m, robot.pose.y_m, station, mode="any")
    order = return_order(
        floor.hospital, order_id=new_order_id("return", robot.robot_id), route=route
    )
    assert await kit.dispatcher.sender.order(robot.robot_id, order)
    await kit.until(lambda: any(o.order_id == order.order_id for o in robot.orders))
    return order


def finished(robot: ScriptedRobot) -> bool:
    o = robot.order
    return o is not None and robot.order_status == "finished" and robot.node_index == len(o.edges)


async def sample(
    robots: list[ScriptedRobot],
    until: Callable[[], bool],
    timeout_s: float,
    *,
    what: Callable[[ScriptedRobot], object],
) -> list[list[object]]:
    """``what(robot)`` of every robot every 10 ms until ``until()``."""
    samples = []
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout_s
    while not until():
        samples.append([what(r) for r in robots])
        assert loop.time() < deadline, f"timed out: {[(r.robot_id, r.node_index) for r in robots]}"
        await asyncio.sleep(0.01)
    return samples
