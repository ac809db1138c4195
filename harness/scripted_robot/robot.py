"""The scripted fake robot: the agent's order rules, without the agent.

It reports what a real agent would, in state (last node, pose, mode, battery,
errors, pause and e-stop) and in events, at the pace its ``Script`` sets.

The order rules (docs/agent-link.md, "Orders" and "Instant actions"):

- the same (order_id, order_update_id) again is ignored; a higher update of the
  running order continues from the last node reached, and is refused with
  ``order_failed`` if it lacks that node;
- another order supersedes the running one, unless the robot is e-stopped, or a
  patient is on board and the new order does not tow: then ``order_failed``;
- at each station node ``arrived`` (with the floor tag scripted for the station,
  if any), then the node's actions in turn: dock -> ``docked`` (or ``dock_failed``
  and the order fails), undock -> ``undocked``, charge until full, stop for its
  duration; after the last node ``completed``;
- pause and e-stop hold the robot where it is, by the agent's own ``Flags`` (an
  e-stop latches; its release leaves the robot paused); cancel follows the agent's
  ``cancel_policy``: before pickup the order ends, with a patient on board the
  robot stops and stays docked for staff.

A failure is reported as the agent reports it, ``dock_failed`` or ``lane_lost``
alone (a lost lane also leaves a fatal error in the state), never followed by an
``order_failed``: the dispatcher must react to the same facts as from a robot.
"""

from __future__ import annotations

import asyncio
import logging
import math
from typing import Any, Literal

from harness.scripted_robot.lane_walk import lane_path
from harness.scripted_robot.script import Script
from protocol.agent_link import (
    ErrorEntry,
    EventKind,
    InstantAction,
    NodeAction,
    ObstacleKind,
    Order,
    OrderNode,
    OrderProgress,
    OrderStatus,
    Pose,
    RobotMode,
    State,
    Telemetry,
)
from robot_agent.link_client import AgentLinkClient
from robot_agent.mission.instant_actions import Flags, cancel_policy

Activity = Literal["idle", "driving", "docking", "charging", "waiting"]
HOLD_POLL_S = 0.02  # [s] how often a paused or e-stopped robot looks whether it may go on
log = logging.getLogger("towfleet.agent.fake")


class ScriptedRobot:
    """A ``LinkHandler`` that pretends to drive; set ``client`` for it to send events.

    ``orders`` and ``actions`` record everything the dispatcher sent, as sent, so a
    test can say what the dispatcher asked for, whatever the robot made of it.
    """

    def __init__(
        self,
        robot_id: str,
        pose: Pose,
        *,
        battery_soc: float = 0.9,
        script: Script | None = None,
        docked: bool = False,
    ) -> None:
        self.robot_id = robot_id
        self.script = script or Script()
        self.pose = pose
        self.battery_soc = battery_soc
        self.docked = docked  # a chair on the pads: a patient on board (an agent restarted)
        self.flags = Flags()
        self.activity: Activity = "idle"
        self.charging = False
        self.speed_mps = 0.0
        self.errors: list[ErrorEntry] = []
        self.order: Order | None = None
        self.order_status: OrderStatus = "finished"
        self.node_index = 0
        self.edge_done_m = 0.0
        self.holding = False  # stopped at ``Script.hold_at``, waiting for ``release()``
        self.awaiting_release = False  # at the base's end, waiting for an order update
        self.orders: list[Order] = []
        self.actions: list[InstantAction] = []
        self.client: AgentLinkClient | None = None
        self._task: asyncio.Task[None] | None = None
        self._released = asyncio.Event()  # a latch: every hold passes until it is cleared

    # -- what a person or a test sees and does ---------------------------------------

    @property
    def paused(self) -> bool:
        return self.flags.paused

    @property
    def estopped(self) -> bool:
        return self.flags.estopped

    @estopped.setter
    def estopped(self, pressed: bool) -> None:
        """The e-stop button on the robot itself, not one sent by the dispatcher."""
        self.flags.estopped = pressed

    @property
    def mode(self) -> RobotMode:
        """As the agent derives it: docking, else towing with a chair, else driving or not."""
        if self.activity == "docking":
            return "docking"
        if self.docked:
            return "towing"
        return "standalone" if self.activity == "driving" else "idle"

    def release(self) -> None:
        """Let a scripted hold go on (and every later one, until ``_released`` is cleared)."""
        self._released.set()

    async def report_blocked(self, obstacle: ObstacleKind, *, for_s: float) -> None:
        """Say, as the agent's protective field does, that ``obstacle`` ahead has held the
        robot for ``for_s`` (a test holds it there with ``Script.hold_at``)."""
        article = "an" if obstacle[0] in "aeiou" else "a"
        reason = f"blocked by {article} {obstacle} 0.60 m ahead for {for_s:.0f} s"
        await self._emit(
            "blocked", order_id=self._order_id(), obstacle=obstacle, blocked_for_s=for_s,
            reason=reason,
        )  # fmt: skip

    async def report_clear(self, *, after_s: float) -> None:
        """Say the way in front is clear again (the agent's ``unblocked``)."""
        reason = f"the way is clear again after {after_s:.0f} s"
        await self._emit(
            "unblocked", order_id=self._order_id(), blocked_for_s=after_s, reason=reason
        )

    def _order_id(self) -> str | None:
        return self.order.order_id if self.order else None

    def stop(self) -> None:
        """Stop working on the current order at once (superseded, cancelled, test over)."""
        if self._task is not None:
            self._task.cancel()
            self._task = None
        self.activity, self.speed_mps = "idle", 0.0
        self.holding = self.charging = False

    # -- LinkHandler --------------------------------------------------------------------

    def current_state(self) -> State:
        o = self.order
        return State(
            robot_id=self.robot_id,
            order_id=o.order_id if o else None,
            order_update_id=o.order_update_id if o else None,
            order_status=self._reported_status() if o else None,
            last_node_id=o.nodes[self.node_index].node_id if o else None,
            last_node_index=self.node_index if o else None,
            edge_distance_done_m=self.edge_done_m,
            pose=self.pose,
            mode=self.mode,
            battery_soc=round(min(1.0, max(0.0, self.battery_soc)), 4),
            charging=self.charging,
            speed_mps=self.speed_mps,
            cross_track_m=0.01 * math.sin(self.edge_done_m) if self.speed_mps else 0.0,
            errors=list(self.errors),
            paused=self.paused,
            estopped=self.estopped,
            driving=self.speed_mps > 0,
        )

    def current_progress(self) -> OrderProgress | None:
        o = self.order
        if o is None:
            return None
        return OrderProgress(
            order_id=o.order_id,
            order_update_id=o.order_update_id,
            last_node_index=self.node_index,
            last_node_id=o.nodes[self.node_index].node_id,
            edge_distance_done_m=self.edge_done_m,
            status=self._reported_status(),
        )

    def _reported_status(self) -> OrderStatus:
        held = self.paused or self.estopped
        return "paused" if held and self.order_status == "executing" else self.order_status

    async def on_order(self, order: Order) -> None:
        self.orders.append(order)
        current = self.order
        if current is not None and current.order_id == order.order_id:
            if order.order_update_id > current.order_update_id:
                await self._update(order)
            return  # the same order again (a resend after a reconnect): nothing to do
        refusal = self._refusal(order)
        if refusal is not None:
            await self._emit("order_failed", order_id=order.order_id, reason=refusal)
            return
        if current is not None and self.order_status == "executing":
            log.info("%s: order %s superseded", self.robot_id, current.order_id)
        log.info("%s: order %s: %d edges", self.robot_id, order.order_id, len(order.edges))
        self.stop()
        self.order, self.node_index, self.edge_done_m = order, 0, 0.0
        self.order_status, self.errors = "executing", []
        self._task = asyncio.create_task(self._run())

    def _refusal(self, order: Order) -> str | None:
        if self.estopped:
            return "e-stopped; cancel it first"
        if self.docked and order.edges and order.edges[0].drive_mode != "towing":
            return f"order {order.order_id} refused: a patient is on board and it does not tow"
        return None

    async def on_instant_action(self, action: InstantAction) -> None:
        log.info("%s: instant action %s", self.robot_id, action.action_type)
        self.actions.append(action)
        if action.action_type == "cancel":
            await self._cancel(action.order_id)
        elif self.flags.apply(action.action_type) and self.flags.holding:
            self.speed_mps = 0.0

    async def _cancel(self, order_id: str | None) -> None:
        order = self.order
        if order is None or order_id not in (None, order.order_id):
            return
        policy = cancel_policy(
            order_active=self.order_status == "executing", patient_on_board=self.docked
        )
        if policy == "ignore":
            return
        self.stop()
        self.order_status = "cancelled"
        if policy == "hold_patient":
            reason = "cancelled with a patient on board: holding at the next safe point for staff"
            self.errors = [ErrorEntry(code="holding_patient", level="warning", message=reason)]
        else:
            reason = "cancelled by the dispatcher before pickup"
        await self._emit("cancelled", order_id=order.order_id, reason=reason)

    async def stream_telemetry(self, period_s: float = 1.0) -> None:
        """Telemetry about once every ``period_s`` while driving, as the agent sends it."""
        while True:
            await asyncio.sleep(period_s)
            telemetry = self.telemetry()
            if telemetry is not None and self.client is not None:
                await self.client.send_telemetry(telemetry)

    def telemetry(self, *, points: int = 8, spacing_m: float = 0.25) -> Telemetry | None:
        """The next lane points ahead, like the real agent's waypoints (None when not driving)."""
        o = self.order
        if o is None or self.speed_mps == 0.0 or self.node_index >= len(o.edges):
            return None
        path = lane_path(o.edges[self.node_index])
        ahead = path.points_ahead(self.edge_done_m, count=points, spacing_m=spacing_m)
        return Telemetry(robot_id=self.robot_id, waypoints=ahead)

    # -- the order, node by node --------------------------------------------------------

    async def _update(self, order: Order) -> None:
        """Continue from the last node reached, on the update's edge from there."""
        assert self.order is not None
        base = self.order.nodes[self.node_index].node_id
        ids = [n.node_id for n in order.nodes]
        if base not in ids:
            reason = f"update {order.order_update_id} does not contain the last node {base!r}"
            await self._emit("order_failed", order_id=order.order_id, reason=reason)
            return
        old, new_index = self.order.edges, ids.index(base)
        old_edge = old[self.node_index] if self.node_index < len(old) else None
        new_edge = order.edges[new_index] if new_index < len(order.edges) else None
        same_way = (
            old_edge is not None
            and new_edge is not None
            and (old_edge.lane_id, old_edge.direction) == (new_edge.lane_id, new_edge.direction)
        )
        self.edge_done_m = self.edge_done_m if same_way else 0.0
        self.order, self.node_index = order, new_index

    async def _run(self) -> None:
        """Follow the (possibly updated) order node by node; a node's actions run once."""
        done_node: str | None = None
        await self._hold_before(0)
        while self.order is not None and self.order_status == "executing":
            order = self.order
            node = order.nodes[self.node_index]
            if node.node_id != done_node:
                if not await self._at_node(order, node):
                    return
                done_node = node.node_id
            if self.node_index >= len(order.edges):
                self._finish("finished")
                await self._emit("completed", order_id=order.order_id)
                return
            await self._hold_before(self.node_index + 1)
            if not await self._await_release():
                return
            order = self.order
            if await self._drive(order, self.node_index):
                self.node_index, self.edge_done_m = self.node_index + 1, 0.0

    async def _await_release(self) -> bool:
        """Wait at the base's end until an update releases the next edge (VDA 5050);
        False if the order ended meanwhile."""
        while True:
            order = self.order
            if order is None or self.order_status != "executing":
                return False
            if order.edges[self.node_index].released:
                self.awaiting_release = False
                return True
            self.awaiting_release, self.activity, self.speed_mps = True, "idle", 0.0
            await asyncio.sleep(HOLD_POLL_S)

    async def _hold_before(self, node_index: int) -> None:
        """Wait short of ``node_index`` if the script says so, still at the node before."""
        if self.script.hold_at == node_index and not self._released.is_set():
            self.holding, self.speed_mps = True, 0.0
            self.activity = "driving" if node_index > 0 else "idle"  # stopped on the edge
            await self._released.wait()
            self.holding = False

    async def _at_node(self, order: Order, node: OrderNode) -> bool:
        """At ``node``: announce a station, then its actions; False if one failed."""
        p = node.position
        yaw = p.yaw_rad if p.yaw_rad is not None else self.pose.yaw_rad
        self.pose = Pose(x_m=p.x_m, y_m=p.y_m, yaw_rad=yaw)
        self.activity, self.speed_mps = "idle", 0.0
        if node.kind == "station":
            tag_id = self.script.arrival_tags.get(node.station or "")
            where = {"node_id": node.node_id, "station": node.station}
            await self._emit("arrived", order_id=order.order_id, **where, tag_id=tag_id)
        for action in node.actions:
            if not await self._act(order, node, action):
                return False
            self.activity = "idle"
        return True

    async def _act(self, order: Order, node: OrderNode, action: NodeAction) -> bool:
        where = {"order_id": order.order_id, "node_id": node.node_id, "station": node.station}
        if action.action_type == "dock":
            return await self._dock(where)
        if action.action_type == "undock":
            self.activity = "docking"
            await self._work(self.script.undock_s)
            self.docked, self.activity = False, "idle"
            await self._emit("undocked", **where)
        elif action.action_type == "charge":
            await self._charge()
        else:
            self.activity = "waiting"
            await self._work(action.duration_s)
        return True

    async def _dock(self, where: dict[str, Any]) -> bool:
        self.activity = "docking"
        reason = self.script.dock_fails
        await self._work(self.script.dock_s * (0.7 if reason else 1.0))
        if reason:
            self._finish("failed")
            await self._emit("dock_failed", **where, reason=reason)
            return False
        self.docked, self.activity = True, "idle"
        await self._emit("docked", **where)
        return True

    async def _charge(self) -> None:
        """Charge until full, as the agent does: the charge order runs until then (or a cancel)."""
        self.activity, self.charging = "charging", True
        while self.battery_soc < 1.0:
            await self._step()
            self.battery_soc = min(1.0, self.battery_soc + self._charge_gain())
        self.charging = False

    def _charge_gain(self) -> float:
        s = self.script
        return (
            s.charge_per_step
            if s.step_s is not None
            else s.charge_soc_per_s * s.tick_s * s.time_scale
        )

    # -- driving an edge ----------------------------------------------------------------

    async def _drive(self, order: Order, index: int) -> bool:
        """Drive edge ``index``: in one step, or walking its lane points.

        False if the order changed meanwhile (superseded, updated, cancelled) or the
        lane was lost; the pose follows the lane either way.
        """
        edge = order.edges[index]
        path = lane_path(edge)
        towing = edge.drive_mode == "towing"
        speed = self.script.towing_speed_mps if towing else self.script.speed_mps
        lose_at = self._lane_loss_m(towing, index + 1, path.length_m)
        self.activity = "driving"
        while True:
            self.speed_mps = speed
            await self._step()
            if self.order is not order or self.order_status != "executing":
                return False
            s = self.script
            stride = path.length_m if s.step_s is not None else speed * s.tick_s * s.time_scale
            done = min(self.edge_done_m + stride, path.length_m, lose_at)
            self.battery_soc = max(
                0.0, self.battery_soc - (done - self.edge_done_m) * s.drain_soc_per_m
            )
            self.edge_done_m, self.pose = done, path.pose_at(done)
            if done >= lose_at:
                await self._lose_lane(order, index)
                return False
            if done >= path.length_m:
                self.speed_mps = 0.0
                return True

    def _lane_loss_m(self, towing: bool, node_index: int, length_m: float) -> float:
        """[m] along the edge into ``node_index`` where the script loses the lane (inf: never)."""
        at = self.script.lane_lost_at
        hit = at == node_index if isinstance(at, int) else at == "towing" and towing
        return length_m * self.script.lane_lost_after if hit else math.inf

    async def _lose_lane(self, order: Order, index: int) -> None:
        edge, p = order.edges[index], self.pose
        reason = self.script.lane_lost_reason or (
            f"lane {edge.color} ({edge.lane_id}) lost on edge {edge.edge_id} "
            f"at ({p.x_m:.2f}, {p.y_m:.2f}): no tape in view"
        )
        self.errors = [ErrorEntry(code="lane_lost", level="fatal", message=reason)]
        self._finish("failed")
        await self._emit("lane_lost", order_id=order.order_id, reason=reason)

    # -- time ---------------------------------------------------------------------------

    async def _step(self) -> None:
        """One step of wall clock (a node step, or a walking tick), then wait while held."""
        s = self.script
        await asyncio.sleep(s.step_s if s.step_s is not None else s.tick_s)
        while self.flags.holding:
            self.speed_mps = 0.0
            await asyncio.sleep(HOLD_POLL_S)

    async def _work(self, sim_s: float) -> None:
        """Spend ``sim_s`` simulated seconds on an action (node by node: one step)."""
        if self.script.step_s is not None:
            await self._step()
            return
        left = sim_s
        while left > 0:
            await self._step()
            left -= self.script.tick_s * self.script.time_scale

    def _finish(self, status: OrderStatus) -> None:
        self.order_status, self.activity, self.speed_mps = status, "idle", 0.0

    async def _emit(self, kind: EventKind, **fields: Any) -> None:
        log.info(
            "%s: %s %s", self.robot_id, kind, fields.get("station") or fields.get("reason") or ""
        )
        if self.client is not None:
            await self.client.send_event(kind, pose=self.pose, **fields)
