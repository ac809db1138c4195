"""A scripted robot behind the real agent-link client, for the dispatcher's tests.

It executes orders node by node (``Script.step_s`` per node), teleporting to each
node, reporting state and the events a real agent sends (arrived, docked,
undocked, completed), and obeys instant actions. ``Script`` injects trouble: a
failed dock, a lost lane at some node, a hold at some node (released by the test);
and names the floor tag that confirms an arrival at a station (none by default).
"""

from __future__ import annotations

import asyncio
import contextlib
from dataclasses import dataclass, field

from protocol.agent_link import (
    ErrorEntry,
    InstantAction,
    Order,
    OrderProgress,
    OrderStatus,
    Pose,
    State,
)
from robot_agent.link_client import AgentLinkClient


@dataclass
class Script:
    step_s: float = 0.03  # [s] time to reach each next node
    dock_fails: str | None = None  # reason for a dock_failed event at the pickup
    lane_lost_at: int | None = None  # node index where the lane is lost
    hold_at: int | None = None  # node index to stop at until ``SimAgent.release()``
    charge_per_step: float = 0.2  # state of charge gained per step while charging
    arrival_tags: dict[str, int] = field(default_factory=dict)  # station -> the tag seen there


@dataclass
class SimAgent:
    robot_id: str
    x: float
    y: float
    soc: float = 0.9
    script: Script = field(default_factory=Script)
    yaw: float = 0.0
    mode: str = "idle"
    order: Order | None = None
    node_index: int = 0
    order_status: OrderStatus = "executing"
    paused: bool = False
    estopped: bool = False
    charging: bool = False
    errors: list[ErrorEntry] = field(default_factory=list)
    orders: list[Order] = field(default_factory=list)
    actions: list[InstantAction] = field(default_factory=list)
    client: AgentLinkClient | None = None
    _task: asyncio.Task[None] | None = None
    _released: asyncio.Event = field(default_factory=asyncio.Event)
    holding: bool = False

    # -- LinkHandler ----------------------------------------------------------------------

    def current_state(self) -> State:
        order = self.order
        return State(
            robot_id=self.robot_id,
            order_id=order.order_id if order else None,
            order_update_id=order.order_update_id if order else None,
            last_node_id=order.nodes[self.node_index].node_id if order else None,
            last_node_index=self.node_index if order else None,
            pose=Pose(x_m=self.x, y_m=self.y, yaw_rad=self.yaw),
            mode=self.mode,  # type: ignore[arg-type]
            battery_soc=min(1.0, max(0.0, self.soc)),
            charging=self.charging,
            errors=list(self.errors),
            paused=self.paused,
            estopped=self.estopped,
            driving=self._task is not None and not self._task.done(),
        )

    def current_progress(self) -> OrderProgress | None:
        if self.order is None:
            return None
        return OrderProgress(
            order_id=self.order.order_id,
            order_update_id=self.order.order_update_id,
            last_node_index=self.node_index,
            last_node_id=self.order.nodes[self.node_index].node_id,
            status=self.order_status,
        )

    async def on_order(self, order: Order) -> None:
        self.stop()
        self.orders.append(order)
        self.order, self.node_index, self.order_status = order, 0, "executing"
        self._task = asyncio.create_task(self._drive(order))

    async def on_instant_action(self, action: InstantAction) -> None:
        self.actions.append(action)
        kind = action.action_type
        if kind == "pause":
            self.paused = True
        elif kind == "resume":
            self.paused = False
        elif kind == "estop":
            self.estopped = True
        elif kind == "release_estop":
            self.estopped = False
            self.paused = True
        elif kind == "cancel":
            await self._cancel(action.order_id)

    async def _cancel(self, order_id: str | None) -> None:
        order = self.order
        if order is None or order_id not in (None, order.order_id):
            return
        if self.order_status == "executing":
            self.stop()
            self.order_status = "cancelled"
            self.mode = "idle"
            await self._event("cancelled", reason="cancelled by the dispatcher")

    # -- test controls --------------------------------------------------------------------

    def release(self) -> None:
        self._released.set()

    def stop(self) -> None:
        if self._task is not None:
            self._task.cancel()
            self._task = None

    # -- driving --------------------------------------------------------------------------

    async def _event(self, kind: str, **fields: object) -> None:
        assert self.client is not None
        order_id = self.order.order_id if self.order else None
        await self.client.send_event(kind, order_id=order_id, **fields)  # type: ignore[arg-type]

    async def _step(self) -> None:
        await asyncio.sleep(self.script.step_s)
        while self.paused or self.estopped:
            await asyncio.sleep(0.01)

    async def _drive(self, order: Order) -> None:
        with contextlib.suppress(asyncio.CancelledError):
            for i, node in enumerate(order.nodes):
                if i > 0:
                    await self._step()
                if self.script.hold_at == i:
                    self.holding = True
                    await self._released.wait()
                    self.holding = False
                self.x, self.y = node.position.x_m, node.position.y_m
                self.node_index = i
                if self.script.lane_lost_at == i:
                    await self._lose_lane()
                    return
                if not await self._actions(
                    node.node_id, node.station, [a.action_type for a in node.actions]
                ):
                    return
            self.order_status = "finished"
            self.mode = "idle"
            await self._event("completed")

    async def _actions(self, node_id: str, station: str | None, actions: list[str]) -> bool:
        if actions:
            tag_id = self.script.arrival_tags.get(station or "")
            await self._event("arrived", node_id=node_id, station=station, tag_id=tag_id)
        if "dock" in actions:
            self.mode = "docking"
            await self._step()
            if self.script.dock_fails:
                self.order_status, self.mode = "failed", "idle"
                await self._event("dock_failed", node_id=node_id, reason=self.script.dock_fails)
                return False
            self.mode = "towing"
            await self._event("docked", node_id=node_id, station=station)
        if "undock" in actions:
            await self._step()
            self.mode = "standalone"
            await self._event("undocked", node_id=node_id, station=station)
        if "charge" in actions:
            self.charging = True
            while self.soc < 1.0:
                await self._step()
                self.soc = min(1.0, self.soc + self.script.charge_per_step)
        return True

    async def _lose_lane(self) -> None:
        self.errors = [
            ErrorEntry(code="lane_lost", level="fatal", message="lane lost: no tape in view")
        ]
        self.order_status, self.mode = "failed", "idle"
        await self._event(
            "lane_lost", reason="no tape in view", pose=Pose(x_m=self.x, y_m=self.y, yaw_rad=0.0)
        )
