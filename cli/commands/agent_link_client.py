"""``towfleet agent-link-client``: a scripted fake robot on the real agent link.

It accepts orders and reports plausible progress by walking each edge's lane
points at a set speed: state at 5 Hz, the events a real agent would send
(arrived, docked, undocked, completed ...), instant actions obeyed. It lets the
dispatcher be exercised before the real agent exists. Scripts:

- ``rides``: everything succeeds;
- ``dock-fail``: docking fails (dock_failed, then order_failed);
- ``lane-lost``: halfway along the first towing edge the lane is lost.

Rules it follows (docs/agent-link.md, "Orders"): a repeated (order_id,
order_update_id) is ignored; a higher update of the running order continues from
the last node reached; another order supersedes the running one, as on the
real agent, unless the robot is e-stopped or has a patient on board and the new
order does not tow (then order_failed); release_estop leaves the robot paused
until resume.
"""

from __future__ import annotations

import argparse
import asyncio
import bisect
import itertools
import logging
import math
import os
import sys
from dataclasses import dataclass
from typing import Any, Literal, get_args

from cli.errors import CliError
from protocol.agent_link import (
    ErrorEntry,
    EventKind,
    InstantAction,
    NodeAction,
    Order,
    OrderEdge,
    OrderNode,
    OrderProgress,
    OrderStatus,
    Pose,
    RobotMode,
    State,
    Telemetry,
)
from robot_agent.link_client import AgentLinkClient, LinkClosedError

Script = Literal["rides", "dock-fail", "lane-lost"]
log = logging.getLogger("towfleet.agent.fake")


@dataclass(frozen=True)
class FakeRobotConfig:
    script: Script = "rides"
    speed_mps: float = 0.6  # [m/s] driving alone
    towing_speed_mps: float = 0.5  # [m/s] with a patient on board
    time_scale: float = 1.0  # simulated seconds per wall-clock second
    dock_s: float = 4.0  # [s] ramp, stopper, expander
    undock_s: float = 3.0  # [s] retract, drive off
    drain_soc_per_m: float = 0.0008  # battery used per metre driven
    charge_soc_per_s: float = 0.002  # battery gained per second on a charger
    tick_s: float = 0.05  # [s] wall-clock step of the walk


class ScriptedRobot:
    """A ``LinkHandler`` that pretends to drive; attach an ``AgentLinkClient`` to send events."""

    def __init__(
        self, robot_id: str, pose: Pose, *, battery_soc: float, config: FakeRobotConfig
    ) -> None:
        self.robot_id = robot_id
        self.config = config
        self.pose = pose
        self.battery_soc = battery_soc
        self.mode: RobotMode = "idle"
        self.charging = self.paused = self.estopped = self.docked = False
        self.speed_mps = 0.0
        self.errors: list[ErrorEntry] = []
        self.order: Order | None = None
        self.status: OrderStatus = "finished"
        self.node_index = 0
        self.edge_done_m = 0.0
        self.client: AgentLinkClient | None = None
        self._task: asyncio.Task[None] | None = None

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
            battery_soc=round(self.battery_soc, 4),
            charging=self.charging,
            speed_mps=self.speed_mps,
            cross_track_m=0.01 * math.sin(self.edge_done_m) if self.speed_mps else 0.0,
            errors=self.errors,
            paused=self.paused,
            estopped=self.estopped,
            driving=self.speed_mps > 0,
        )

    def telemetry(self, *, points: int = 8, spacing_m: float = 0.25) -> Telemetry | None:
        """The next lane points ahead, like the real agent's waypoints (None when not driving)."""
        o = self.order
        if o is None or self.speed_mps == 0.0 or self.node_index >= len(o.edges):
            return None
        trajectory, cum = _polyline(o.edges[self.node_index])
        ahead = [self.edge_done_m + spacing_m * (k + 1) for k in range(points)]
        waypoints = [_pose_at(trajectory, cum, s) for s in ahead if s <= cum[-1]]
        return Telemetry(robot_id=self.robot_id, waypoints=[(p.x_m, p.y_m) for p in waypoints])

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
        return "paused" if held and self.status == "executing" else self.status

    async def on_order(self, order: Order) -> None:
        current = self.order
        if current is not None and current.order_id == order.order_id:
            if order.order_update_id > current.order_update_id:
                await self._update(order)
            return  # the same order again (a resend after a reconnect): nothing to do
        if self.estopped:
            await self._emit(
                "order_failed", order_id=order.order_id, reason="e-stopped; cancel it first"
            )
            return
        if self.docked and order.edges and order.edges[0].drive_mode != "towing":
            reason = f"order {order.order_id} refused: a patient is on board and it does not tow"
            await self._emit("order_failed", order_id=order.order_id, reason=reason)
            return
        if current is not None and self.status in ("executing", "paused"):
            log.info("%s: order %s superseded", self.robot_id, current.order_id)
            if self._task is not None:
                self._task.cancel()
        log.info("%s: order %s: %d edges", self.robot_id, order.order_id, len(order.edges))
        self.order, self.node_index, self.edge_done_m = order, 0, 0.0
        self.status, self.errors, self.charging = "executing", [], False
        self._task = asyncio.create_task(self._run(order))

    async def on_instant_action(self, action: InstantAction) -> None:
        log.info("%s: instant action %s", self.robot_id, action.action_type)
        kind = action.action_type
        if kind in ("pause", "resume"):
            self.paused = kind == "pause"
        elif kind == "estop":
            self.estopped, self.speed_mps = True, 0.0
        elif kind == "release_estop":
            self.estopped, self.paused = False, True  # never drive off on its own
        elif kind == "cancel" and self._cancellable(action.order_id):
            assert self.order is not None
            if self._task is not None:
                self._task.cancel()
            self._finish("cancelled")
            await self._emit("cancelled", order_id=self.order.order_id)

    def _cancellable(self, order_id: str | None) -> bool:
        if self.order is None or self.status not in ("executing", "paused"):
            return False
        return order_id in (None, self.order.order_id)

    # -- execution ----------------------------------------------------------------------

    async def _update(self, order: Order) -> None:
        assert self.order is not None
        base = self.order.nodes[self.node_index].node_id
        ids = [n.node_id for n in order.nodes]
        if base not in ids:
            reason = f"update {order.order_update_id} does not contain the last node {base!r}"
            await self._emit("order_failed", order_id=order.order_id, reason=reason)
            return
        old_edge = (
            self.order.edges[self.node_index] if self.node_index < len(self.order.edges) else None
        )
        self.node_index = ids.index(base)
        new_edge = order.edges[self.node_index] if self.node_index < len(order.edges) else None
        same_way = (
            old_edge
            and new_edge
            and (old_edge.lane_id, old_edge.direction) == (new_edge.lane_id, new_edge.direction)
        )
        self.edge_done_m = self.edge_done_m if same_way else 0.0
        self.order = order

    async def _run(self, order: Order) -> None:
        """Walk the (possibly updated) order node by node; actions at the base node run once."""
        done_node: str | None = None
        while self.order is not None and self.status == "executing":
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
            if await self._drive(order, order.edges[self.node_index]):
                self.node_index, self.edge_done_m = self.node_index + 1, 0.0

    async def _at_node(self, order: Order, node: OrderNode) -> bool:
        p = node.position
        yaw = p.yaw_rad if p.yaw_rad is not None else self.pose.yaw_rad
        self.pose = Pose(x_m=p.x_m, y_m=p.y_m, yaw_rad=yaw)
        if node.kind == "station":
            await self._emit(
                "arrived", order_id=order.order_id, node_id=node.node_id, station=node.station
            )
        for action in node.actions:
            if not await self._act(order, node, action):
                return False
        return True

    async def _act(self, order: Order, node: OrderNode, action: NodeAction) -> bool:
        where = {"order_id": order.order_id, "node_id": node.node_id, "station": node.station}
        if action.action_type == "dock":
            self.mode = "docking"
            if self.config.script == "dock-fail":
                await self._hold(0.7 * self.config.dock_s)
                self.mode = "standalone"
                await self._emit(
                    "dock_failed",
                    **where,
                    reason="casters missed the ramp: chair 7 cm left of centre",
                )
                self._finish("failed")
                await self._emit("order_failed", order_id=order.order_id, reason="docking failed")
                return False
            await self._hold(self.config.dock_s)
            self.docked, self.mode = True, "towing"
            await self._emit("docked", **where)
        elif action.action_type == "undock":
            self.mode = "docking"
            await self._hold(self.config.undock_s)
            self.docked, self.mode = False, "idle"
            await self._emit("undocked", **where)
        elif action.action_type == "charge":
            self.charging, self.mode = True, "idle"
            asyncio.get_running_loop().create_task(self._charge())
        else:
            await self._hold(action.duration_s)
        return True

    async def _drive(self, order: Order, edge: OrderEdge) -> bool:
        """Walk the edge's lane points; False if the order changed or the lane was lost."""
        points, cum = _polyline(edge)
        towing = edge.drive_mode == "towing"
        self.mode = "towing" if towing else "standalone"
        speed = self.config.towing_speed_mps if towing else self.config.speed_mps
        lose_at = cum[-1] / 2 if towing and self.config.script == "lane-lost" else math.inf
        while self.edge_done_m < cum[-1]:
            await self._held()
            if self.order is not order or self.status != "executing":
                return False
            step = min(
                speed * self.config.tick_s * self.config.time_scale, cum[-1] - self.edge_done_m
            )
            self.edge_done_m += step
            self.battery_soc = max(0.0, self.battery_soc - step * self.config.drain_soc_per_m)
            self.speed_mps = speed
            self.pose = _pose_at(points, cum, self.edge_done_m)
            if self.edge_done_m >= lose_at:
                await self._lose_lane(order, edge)
                return False
            await asyncio.sleep(self.config.tick_s)
        self.speed_mps = 0.0
        return True

    async def _lose_lane(self, order: Order, edge: OrderEdge) -> None:
        self.speed_mps = 0.0
        reason = f"{edge.color} lane {edge.lane_id!r} lost {self.edge_done_m:.1f} m into edge {edge.edge_id}"
        self.errors = [ErrorEntry(code="lane_lost", level="fatal", message=reason)]
        await self._emit("lane_lost", order_id=order.order_id, reason=reason)
        self._finish("failed")
        await self._emit("order_failed", order_id=order.order_id, reason=reason)

    async def _held(self) -> None:
        while self.paused or self.estopped:
            self.speed_mps = 0.0
            await asyncio.sleep(self.config.tick_s)

    async def _hold(self, sim_s: float) -> None:
        """Wait ``sim_s`` simulated seconds, not counting time paused or e-stopped."""
        left = sim_s
        while left > 0:
            await self._held()
            await asyncio.sleep(self.config.tick_s)
            left -= self.config.tick_s * self.config.time_scale

    async def _charge(self) -> None:
        while self.charging and self.battery_soc < 1.0:
            await asyncio.sleep(self.config.tick_s)
            gain = self.config.charge_soc_per_s * self.config.tick_s * self.config.time_scale
            self.battery_soc = min(1.0, self.battery_soc + gain)
        self.charging = False

    def _finish(self, status: OrderStatus) -> None:
        self.status, self.speed_mps = status, 0.0
        if not self.docked:
            self.mode = "idle"

    async def _emit(self, kind: EventKind, **fields: Any) -> None:
        log.info(
            "%s: %s %s", self.robot_id, kind, fields.get("station") or fields.get("reason") or ""
        )
        if self.client is not None:
            await self.client.send_event(kind, pose=self.pose, **fields)


def _polyline(edge: OrderEdge) -> tuple[list[tuple[float, float]], list[float]]:
    points = edge.trajectory or [(0.0, 0.0), (0.0, 0.0)]
    cum = [0.0]
    for a, b in itertools.pairwise(points):
        cum.append(cum[-1] + math.dist(a, b))
    if cum[-1] == 0.0:  # no geometry sent: walk the stated length in place
        cum[-1] = edge.distance_m
    return list(points), cum


def _pose_at(points: list[tuple[float, float]], cum: list[float], s_m: float) -> Pose:
    i = max(0, min(len(points) - 2, bisect.bisect_left(cum, s_m) - 1))
    (x0, y0), (x1, y1) = points[i], points[i + 1]
    seg = cum[i + 1] - cum[i]
    t = 0.0 if seg <= 0 else min(1.0, (s_m - cum[i]) / seg)
    return Pose(
        x_m=x0 + t * (x1 - x0), y_m=y0 + t * (y1 - y0), yaw_rad=math.atan2(y1 - y0, x1 - x0)
    )


# -- command line ------------------------------------------------------------------------


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--url", required=True, help="dispatcher, e.g. ws://127.0.0.1:8000")
    parser.add_argument("--robot", required=True, help="robot id (the agent token's robot)")
    parser.add_argument(
        "--token",
        default=os.environ.get("TOWFLEET_AGENT_TOKEN"),
        help="agent token (default: $TOWFLEET_AGENT_TOKEN)",
    )
    parser.add_argument(
        "--script", choices=get_args(Script), default="rides", help="behaviour (default: rides)"
    )
    parser.add_argument(
        "--pose", nargs=3, type=float, metavar=("X_M", "Y_M", "YAW_RAD"), help="start pose in G"
    )
    parser.add_argument(
        "--map", help="hospital map; with --station, start docked-pose at that station"
    )
    parser.add_argument("--station", help="start station (default: the map's first charger)")
    parser.add_argument("--battery-soc", type=float, default=0.9, help="start state of charge 0..1")
    parser.add_argument(
        "--time-scale", type=float, default=1.0, help="simulated seconds per second"
    )
    parser.add_argument("--duration-s", type=float, help="exit after this many seconds")
    parser.set_defaults(run=run)


def _start_pose(args: argparse.Namespace) -> Pose:
    if args.pose:
        return Pose(x_m=args.pose[0], y_m=args.pose[1], yaw_rad=args.pose[2])
    if not args.map:
        raise CliError("give a start: --pose X Y YAW, or --map FILE [--station NAME]")
    from protocol.hospital_map import load_map

    hospital = load_map(args.map)
    names = [s.name for s in hospital.stations]
    chargers = [s.name for s in hospital.stations if s.kind == "charger"]
    name = args.station or next(iter(chargers + names), None)
    if name not in names:
        raise CliError(f"--station: unknown station {name!r} (known: {', '.join(names) or 'none'})")
    p = hospital.station(name).pose
    return Pose(x_m=p.x, y_m=p.y, yaw_rad=p.yaw_rad)


def run(args: argparse.Namespace) -> int:
    if not args.token:
        raise CliError("--token: an agent token is required (or set TOWFLEET_AGENT_TOKEN)")
    if not 0.0 <= args.battery_soc <= 1.0 or args.time_scale <= 0:
        raise CliError("--battery-soc must be in 0..1 and --time-scale positive")
    logging.basicConfig(level=logging.INFO, stream=sys.stderr, format="%(asctime)s %(message)s")
    config = FakeRobotConfig(script=args.script, time_scale=args.time_scale)
    robot = ScriptedRobot(
        args.robot, _start_pose(args), battery_soc=args.battery_soc, config=config
    )
    try:
        client = AgentLinkClient(
            args.url, args.robot, args.token, robot, agent_version="towfleet-fake/0.1"
        )
    except ValueError as exc:
        raise CliError(f"--url: {exc}") from None
    robot.client = client
    try:
        asyncio.run(_serve(robot, client, args.duration_s))
    except LinkClosedError as exc:
        raise CliError(
            f"the dispatcher refused robot {args.robot!r} ({exc.code}): {exc.reason}"
        ) from None
    return 0


async def _serve(robot: ScriptedRobot, client: AgentLinkClient, duration_s: float | None) -> None:
    task = asyncio.create_task(client.run())
    extras = asyncio.create_task(_send_telemetry(robot, client))
    try:
        await asyncio.wait_for(asyncio.shield(task), duration_s)
    except TimeoutError:
        pass
    finally:
        extras.cancel()
        await client.close()
        await task


async def _send_telemetry(
    robot: ScriptedRobot, client: AgentLinkClient, period_s: float = 1.0
) -> None:
    while True:
        await asyncio.sleep(period_s)
        telemetry = robot.telemetry()
        if telemetry is not None:
            await client.send_telemetry(telemetry)
