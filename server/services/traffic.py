"""Traffic management: reservations granted ahead along each robot's order, released behind.

Every order leaves through ``OrderSender``, which hands it to ``TrafficService.shape``
first: the order's edges become resource steps (``routing.traffic``), the robot is
granted what is free ahead, and the order goes out with that much released (its
base) and the rest unreleased (its horizon). The robot stops at the last released
node. As its states report progress (last node, distance along the edge), what it
has left behind is released and every waiting robot is reconsidered; a robot whose
base grows gets an order update with a higher ``order_update_id``.

Reservations are written to the database (``traffic_plans``, ``traffic_holds``)
before the order that relies on them is sent, and read back when the dispatcher
starts, so a restarted dispatcher grants nobody what another robot still holds.

A robot standing with no order in another's way is sent aside
(``server.services.traffic_yield``). Deadlocks: the wait-for graph (robot ->
robots holding what it waits for) is checked on every pass; in a cycle the robot
with the least claim to go on (no patient on board, not urgent, last by id)
yields: a ride before its pickup is cancelled (back to the queue), and the robot
drives aside to a free slot off the others' routes.
"""

from __future__ import annotations

import asyncio
import logging
import math
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field

from protocol.agent_link import Order, State
from routing import Route
from routing.orders import with_base
from routing.traffic.allocation import (
    Grant,
    Plan,
    Refusal,
    TrafficTable,
    find_cycles,
    plan_of,
)
from routing.traffic.resources import ResourceMap, Step
from server.db.session import Database
from server.services.event_bus import EventBus
from server.services.fleet import Fleet
from server.services.floor_plan import FloorPlan
from server.services.traffic_blocked import Blockages
from server.services.traffic_reroute import Rerouting
from server.services.traffic_store import load_traffic, save_traffic
from server.services.traffic_view import TrafficFigures, traffic_snapshot
from server.services.traffic_yield import Yielding

log = logging.getLogger("towfleet.dispatcher")
CLEAR_M = 1.6  # [m] a resource is left once the robot is this far past it (robot + chair)
ADOPT_S = 10.0  # [s] an order the robot's states never show in this long is dropped
UNRESOLVED_S = 30.0  # [s] a deadlock still there this long after its resolution is unresolved
YIELD_AGAIN_S = 6.0  # [s] a deadlock still there: the next robot in it yields
STAND_MOVE_M = 0.2  # [m] a standing robot's resource is looked up again after this move
STAND_REACH_M = 0.6  # [m] a robot standing this close to a tape (a half-width each) blocks it
ROBOT_NEAR_M = 1.2  # [m] an obstacle seen this close to a robot's centre is that robot or chair

Send = Callable[[str, Order], Awaitable[bool]]
Cancel = Callable[[str, str, str], Awaitable[bool]]


@dataclass
class _Cycle:
    since: float
    yielded_at: float = -1e9
    tried: set[str] = field(default_factory=set)
    counted: bool = False  # as unresolved


class TrafficService:
    def __init__(
        self, *, db: Database, bus: EventBus, fleet: Fleet, floor: FloorPlan, resources: ResourceMap
    ) -> None:
        self.db = db
        self.bus = bus
        self.fleet = fleet
        self.resources = resources
        self.table = TrafficTable(resources)
        self.slot_of = {st: r.id for r in resources.resources.values() for st in r.stations}
        self.making_way = Yielding(floor, resources, self.table)
        self.orders: dict[str, Order] = {}
        self.sent_at: dict[str, float] = {}
        self.waiting_since: dict[str, float] = {}
        self.figures = TrafficFigures()
        self.send: Send | None = None
        self.cancel: Cancel | None = None
        self._stand_at: dict[str, tuple[float, float]] = {}
        self._cycles: dict[frozenset[str], _Cycle] = {}
        self._persist_lock = asyncio.Lock()
        self.in_the_way: dict[str, set[str]] = {}  # standing robots a ride's route needs
        self.blockages = Blockages(table=self.table, bus=bus, fleet=fleet, floor=floor)
        self.rerouting = Rerouting(
            db=db,
            bus=bus,
            floor=floor,
            table=self.table,
            blockages=self.blockages,
            orders=self.orders,
            renamed=self._renamed,
        )

    # -- orders ---------------------------------------------------------------------------

    async def shape(self, robot_id: str, order: Order, *, urgent: bool = False) -> Order:
        """``order`` with its base released as far as is free; reservations stored first."""
        self._stand_unseen(robot_id)
        plan = plan_of(order, self.resources, urgent=urgent)
        unseen = self._unseen(robot_id)
        if unseen:  # nothing granted past where it stands until it is known where all stand
            grant = self.table.admit(robot_id, plan, hold_back=unseen)
        else:
            grant = self.table.admit(robot_id, plan)
        self.orders[robot_id] = order
        self.sent_at[robot_id] = time.monotonic()
        self._note_wait(robot_id, grant)
        await self.persist([robot_id])
        return with_base(order, grant.released_edges, order_update_id=order.order_update_id)

    def chairs_waiting(self, pickups: dict[str, str]) -> None:
        """Pickup -> the robot coming for the chair waiting there: nobody else drives
        through those slots (the chair stands on the tape)."""
        self.table.chairs = {
            self.slot_of[p]: robot for p, robot in pickups.items() if p in self.slot_of
        }

    def passes_occupied(
        self, robot_id: str, route: Route, *, pickup: str | None = None
    ) -> str | None:
        """The first slot or junction on ``route`` where another robot stands (no order,
        or waiting at its start) or where another's order ends, with the rest of the
        route in the same corridor (a row of stations on a dead-end tape: that robot
        could only leave past this one); None if there is none. A robot standing with no
        order anywhere on the route is asked to make way; where the route goes on
        through a junction after it, it can leave ahead of this one, so it is not in
        the way of the assignment."""
        finals = {p.final: rid for rid, p in self.table.plans.items() if p.final}
        here = self.table.holds.get(robot_id, {})
        steps = [
            s
            for leg in route.legs
            for s in self.resources.steps(leg.lane_id, leg.start_s_m, leg.end_s_m, leg.direction)
        ]
        corridor = [self.resources.resources[s.resource].corridor for s in steps]
        own = self.slot_of.get(pickup or "")
        if own is not None:  # nobody else is on its way through the chair's slot ...
            ways = {s.resource for s in steps} - {own}
            for rid in self.table.plans:
                if rid == robot_id or own not in self.remaining(rid) - {
                    self.table.plans[rid].final
                }:
                    continue
                if self.table.reaches_first(rid, own, ways):
                    continue  # ... but one deeper in the row, out past the chair after it
                return f"{own} (robot {rid} drives through it)"
        for i, step in enumerate(steps):
            if here.get(step.resource) == 0:
                continue  # where the robot stands now: it drives out of it
            if step.resource in self.table.chairs and step.resource != own:
                return f"{step.resource} (a chair waits there for its ride)"
            exclusive = self.resources.resources[step.resource].exclusive
            in_row = all(c == corridor[i] for c in corridor[i + 1 :])
            for rid, held in self.table.holds.items():
                if rid != robot_id and held.get(step.resource) == 0:
                    if rid not in self.table.plans:  # aside: off the whole route
                        self.in_the_way.setdefault(rid, set()).update(x.resource for x in steps)
                    if exclusive and in_row:
                        return f"{step.resource} (robot {rid} stands there)"
            if not exclusive or not in_row:
                continue  # a robot standing on the tape is asked to make way
            if finals.get(step.resource, robot_id) != robot_id:
                return f"{step.resource} (robot {finals[step.resource]} stops there)"
        return None

    def standing_on(self, robot_id: str, route: Route, *, segments: bool = False) -> str | None:
        """The first other robot with no order standing on a slot or junction of ``route``
        (``segments``: on any of its resources)."""
        for leg in route.legs:
            for step in self.resources.steps(
                leg.lane_id, leg.start_s_m, leg.end_s_m, leg.direction
            ):
                if not segments and not self.resources.resources[step.resource].exclusive:
                    continue
                if self.table.holds.get(robot_id, {}).get(step.resource) == 0:
                    continue
                for rid, held in self.table.holds.items():
                    if (
                        rid != robot_id
                        and rid not in self.table.plans
                        and held.get(step.resource) == 0
                    ):
                        return rid
        return None

    async def clear_the_way(self) -> None:
        """Send aside the robots with no order that stood on a route the assigner wanted."""
        asked, self.in_the_way = self.in_the_way, {}
        for robot_id, resources in asked.items():
            if robot_id in self.table.plans or self.busy_making_way(robot_id):
                continue
            pose = self.fleet.live_of(robot_id).pose
            xy = None if pose is None else (pose[0], pose[1])
            await self._aside(robot_id, xy, resources)

    def slots_passed(self, route: Route) -> int:
        """Station slots a route drives through before its end (deepest-first filling)."""
        steps = [
            s
            for leg in route.legs
            for s in self.resources.steps(leg.lane_id, leg.start_s_m, leg.end_s_m, leg.direction)
        ]
        return sum(1 for s in steps[:-1] if self.resources.resources[s.resource].kind == "slot")

    # -- progress -------------------------------------------------------------------------

    async def on_state(self, robot_id: str, state: State) -> None:
        self.table.at[robot_id] = (state.pose.x_m, state.pose.y_m)
        order = self.orders.get(robot_id)
        if order is None:
            first = robot_id not in self.table.holds
            self._stand(robot_id, state.pose.x_m, state.pose.y_m)
            if first:  # where it stands is known now: what waited for that may go
                await self.reconsider()
            return
        if state.order_id != order.order_id:
            if time.monotonic() - self.sent_at.get(robot_id, 0.0) > ADOPT_S:
                await self._end(robot_id, state)
            return
        if state.order_status in ("finished", "failed", "cancelled"):
            await self._end(robot_id, state)
            return
        edge = state.last_node_index or 0
        gone = self.table.progress(robot_id, edge, state.edge_distance_done_m, clear_m=CLEAR_M)
        plan = self.table.plans.get(robot_id)
        docked = plan is not None and plan.held_at_dock and _docked(plan, state)
        if plan is not None and docked:
            plan.docked = True  # the way on from the pickup may be granted now
            await self._grow(robot_id)
        if gone or docked:
            await self.persist([robot_id])
            await self.reconsider()

    async def _end(self, robot_id: str, state: State) -> None:
        order = self.orders.pop(robot_id, None)
        self._stand_at.pop(robot_id, None)
        self._stand(robot_id, state.pose.x_m, state.pose.y_m)
        self._note_wait(robot_id, None)
        await self.persist([robot_id])
        if self.making_way.ended(robot_id, order.order_id if order else None):
            avoid = self.making_way.pending.get(robot_id, set())
            await self._aside(robot_id, (state.pose.x_m, state.pose.y_m), avoid)
        await self.reconsider()

    async def _aside(
        self, robot_id: str, xy: tuple[float, float] | None, avoid: set[str]
    ) -> str | None:
        """Send the robot aside (``Yielding.aside``), unless it cannot drive: e-stopped,
        paused, or with a fatal error (it would only be sent the same order again)."""
        flags = self.fleet.live_of(robot_id).flags
        if flags is not None and (flags[0] or flags[1] or bool(flags[2])):
            return None
        return await self.making_way.aside(robot_id, xy, avoid)

    def robot_near(self, robot_id: str, x_m: float, y_m: float) -> str | None:
        """Another robot whose last reported centre lies within ``ROBOT_NEAR_M`` of floor
        point (x, y): what a depth camera saw there is that robot (or its chair)."""
        for other, xy in self.table.at.items():
            if other != robot_id and math.dist(xy, (x_m, y_m)) <= ROBOT_NEAR_M:
                return other
        return None

    def busy_making_way(self, robot_id: str) -> bool:
        """Driving aside, or about to: the assigner leaves the robot alone meanwhile."""
        if (
            robot_id in self.making_way.yielding
            and robot_id not in self.orders
            and time.monotonic() - self.sent_at.get(robot_id, 0.0) > ADOPT_S
        ):  # its way aside ended without its end being matched (replaced, or never adopted)
            del self.making_way.yielding[robot_id]
        return robot_id in self.making_way.yielding or robot_id in self.making_way.pending

    def towing_now(self, robot_id: str) -> bool:
        order, plan = self.orders.get(robot_id), self.table.plans.get(robot_id)
        if order is None or plan is None or not order.edges:
            return False
        return order.edges[min(plan.edge, len(order.edges) - 1)].drive_mode == "towing"

    def remaining(self, robot_id: str) -> set[str]:
        """The resources still ahead on the robot's order."""
        plan = self.table.plans.get(robot_id)
        if plan is None:
            return set()
        return {s.resource for k in range(plan.edge, len(plan.edges)) for s in plan.edges[k]}

    def _stand(self, robot_id: str, x_m: float, y_m: float) -> None:
        last = self._stand_at.get(robot_id)
        if last is not None and math.dist(last, (x_m, y_m)) < STAND_MOVE_M:
            return
        self._stand_at[robot_id] = (x_m, y_m)
        self.table.at[robot_id] = (x_m, y_m)
        resource = self.resources.at_xy(x_m, y_m, within_m=STAND_REACH_M)
        self.table.stand(robot_id, resource, xy=(x_m, y_m))

    def _unseen(self, robot_id: str) -> tuple[str, ...]:
        """Connected robots (other than ``robot_id``) of which traffic knows no position."""
        return tuple(
            sorted(
                r
                for r in self.fleet.live
                if r != robot_id and r not in self.table.holds and self.fleet.connected(r)
            )
        )

    def _stand_unseen(self, robot_id: str) -> None:
        """Every other robot whose pose the dispatcher knows but whose state traffic has
        not yet seen (a fleet just connected) stands where it is: an order granted now
        must not drive through it."""
        for other, live in self.fleet.live.items():
            if other != robot_id and other not in self.table.holds and live.pose is not None:
                self._stand(other, live.pose[0], live.pose[1])

    def _renamed(self, robot_id: str, old: str, new: str) -> None:
        """A re-routed order replaces ``old``: a robot making way still is."""
        if self.making_way.yielding.get(robot_id) == old:
            self.making_way.yielding[robot_id] = new

    async def reconsider(self) -> None:
        """Route round long blockages, grant the waiting robots what has come free (urgent
        first), then look for deadlocks."""
        await self.rerouting.run()
        waiting = sorted(self.table.waits, key=lambda r: (not self.table.plans[r].urgent, r))
        for robot_id in waiting:
            plan = self.table.plans.get(robot_id)
            if plan is None or self._unseen(robot_id):
                continue
            await self._grow(robot_id)
        await self._standing_in_the_way()
        for robot_id, avoid in list(self.making_way.pending.items()):
            if robot_id not in self.orders:  # its ride was cancelled, its way aside not sent yet
                pose = self.fleet.live_of(robot_id).pose
                xy = None if pose is None else (pose[0], pose[1])
                await self._aside(robot_id, xy, avoid)
        await self._deadlocks()

    async def _grow(self, robot_id: str) -> None:
        """Grant the robot what has come free ahead; an order update if its base grew."""
        before = self.table.plans[robot_id].released_edges
        grant = self.table.extend(robot_id)
        self._note_wait(robot_id, grant)
        if grant.released_edges > before:
            await self._release(robot_id, grant.released_edges)

    async def _standing_in_the_way(self) -> None:
        """Robots with no order that stand where a waiting robot must go, or inside what
        another has been granted (it connected, or stopped there, after the grant): sent
        aside."""
        asked: list[tuple[str, str]] = [
            (robot_id, other) for robot_id, wait in self.table.waits.items() for other in wait.by
        ]
        for robot_id in self.table.plans:
            base = {r for r, d in self.table.holds.get(robot_id, {}).items() if d != 0}
            asked += [
                (robot_id, other)
                for other, held in self.table.holds.items()
                if other != robot_id and other not in self.table.plans and base & set(held)
            ]
        for robot_id, other in asked:
            if other in self.table.plans or self.busy_making_way(other):
                continue
            pose = self.fleet.live_of(other).pose
            xy = None if pose is None else (pose[0], pose[1])
            await self._aside(other, xy, self.remaining(robot_id))

    async def _release(self, robot_id: str, released_edges: int) -> None:
        order = self.orders[robot_id]
        update = with_base(order, released_edges, order_update_id=order.order_update_id + 1)
        self.orders[robot_id] = update
        await self.persist([robot_id])
        self.bus.publish(
            "traffic.updated", {"robot_id": robot_id, "released_edges": released_edges}
        )
        if self.send is not None:
            await self.send(robot_id, update)

    def _note_wait(self, robot_id: str, grant: Grant | None) -> None:
        waiting = grant is not None and grant.refusal is not None
        now = time.monotonic()
        if waiting and robot_id not in self.waiting_since:
            self.waiting_since[robot_id] = now
        elif not waiting and robot_id in self.waiting_since:
            self.figures.waits_s.append(now - self.waiting_since.pop(robot_id))

    # -- deadlocks ------------------------------------------------------------------------

    async def _deadlocks(self) -> None:
        """Find the wait-for cycles (``find_cycles``: one that cannot be broken must not
        hide the others); in each make one robot yield, another every ``YIELD_AGAIN_S``
        while it lasts; count it resolved when it is gone, unresolved after ``UNRESOLVED_S``."""
        now = time.monotonic()
        keys = set()
        for cycle in find_cycles(self._wait_for()):
            key = frozenset(cycle)
            keys.add(key)
            seen = self._cycles.get(key)
            if seen is None:
                seen = self._cycles[key] = _Cycle(now)
                self.figures.detected += 1
                log.warning("traffic deadlock: %s", " -> ".join(cycle))
                self.bus.publish("traffic.deadlock", {"robots": cycle})
            if now - seen.yielded_at >= YIELD_AGAIN_S:
                victim = self._victim([r for r in cycle if r not in seen.tried] or cycle)
                seen.tried.add(victim)
                seen.yielded_at = now
                await self._yield(victim, cycle)
            if not seen.counted and now - seen.since > UNRESOLVED_S:
                self.figures.unresolved += 1
                seen.counted = True
        for other in [k for k in self._cycles if k not in keys]:
            if not self._cycles.pop(other).counted:
                self.figures.resolved += 1

    def _wait_for(self) -> dict[str, set[str]]:
        """The table's wait-for graph, and a robot with no order that found no way aside
        waiting for the robots it stands in the way of (whose ways are all it could take):
        a cycle, so one of those yields. A robot refused a slot where a chair waits waits
        for the robot coming for that chair; a robot held (``blocked``) on its granted way
        waits for the robots standing on it (``TrafficTable.on_way``)."""
        graph = self.table.wait_for()
        for robot_id in self.table.plans:
            if self.fleet.live_of(robot_id).blocked is None:
                continue  # not held (yet): the one standing there may still drive off
            for other in self.table.on_way(robot_id):
                graph.setdefault(robot_id, set()).add(other)
        for robot_id, wait in self.table.waits.items():
            chair_of = self.table.chairs.get(wait.resource)
            if chair_of is not None and chair_of != robot_id:  # its robot takes the chair away
                graph.setdefault(robot_id, set()).add(chair_of)
        for robot_id, waits_for in list(graph.items()):
            for other in waits_for:
                if other in self.making_way.stuck and other not in self.table.plans:
                    graph.setdefault(other, set()).add(robot_id)
        return graph

    def _victim(self, cycle: list[str]) -> str:
        def claim(robot_id: str) -> tuple[bool, bool, bool, list[int]]:
            plan = self.table.plans.get(robot_id)
            urgent = plan is not None and plan.urgent
            idle = robot_id not in self.orders  # nothing to cancel: it is already asked aside
            return (idle, self.towing_now(robot_id), urgent, [-ord(c) for c in robot_id])

        return min(cycle, key=claim)

    async def _yield(self, robot_id: str, cycle: list[str]) -> None:
        """The victim makes way: a ride before pickup is cancelled first, then it drives aside."""
        order = self.orders.get(robot_id)
        if order is None or self.towing_now(robot_id):
            return  # a patient on board: it is not the one to back away
        avoid = set().union(*(self.remaining(r) for r in cycle if r != robot_id))
        if order.order_id.startswith("ride-") and self.cancel is not None:
            log.warning(
                "traffic: robot %s yields: ride order %s cancelled", robot_id, order.order_id
            )
            self.making_way.pending[robot_id] = avoid
            await self.cancel(robot_id, order.order_id, "making way to break a traffic deadlock")
            return
        pose = self.fleet.live_of(robot_id).pose
        await self._aside(robot_id, None if pose is None else (pose[0], pose[1]), avoid)

    # -- persistence ----------------------------------------------------------------------

    async def persist(self, robot_ids: list[str]) -> None:
        """Store the robots' plans and holds; one write at a time, or two passes for one
        robot (its state and a reconsider) each delete, then both insert its holds."""
        async with self._persist_lock:
            await save_traffic(self.db, self.table, self.orders, robot_ids)

    async def restore(self) -> int:
        """Read back the stored plans and holds; returns how many robots hold something.

        Nothing more is granted here: a robot whose base could grow now is noted as
        waiting, and the next pass sends it the update."""
        plans, holds = await load_traffic(self.db)
        for stored in plans:
            plan = plan_of(stored.order, self.resources, urgent=stored.urgent)
            plan.released_edges = stored.released_edges
            plan.docked = plan.dock_node is not None and stored.released_edges > plan.dock_node
            self.table.plans[stored.robot_id] = plan
            self.orders[stored.robot_id] = stored.order
            self.sent_at[stored.robot_id] = time.monotonic()
        for robot_id, resource, direction in holds:
            if resource in self.resources.resources:
                self.table.holds.setdefault(robot_id, {})[resource] = direction
        for robot_id, plan in self.table.plans.items():
            self.table.holds.setdefault(robot_id, {})
            if plan.released_edges < len(plan.edges):
                nxt = plan.edges[plan.released_edges]
                why = self.table.refusal(robot_id, nxt)
                self.table.waits[robot_id] = why or Refusal(
                    nxt[0].resource if nxt else "", (), "restored: released on the next pass"
                )
        return len(self.table.holds)

    # -- what the API shows ---------------------------------------------------------------

    def snapshot(self) -> dict[str, object]:
        """What ``GET /api/v1/traffic`` shows (``server.services.traffic_view``)."""
        return traffic_snapshot(
            self.table, self.resources, self.figures, waiting_since=self.waiting_since
        )


def _docked(plan: Plan, state: State) -> bool:
    """Whether the robot has docked at its plan's dock node (it tows from there)."""
    node, dock = state.last_node_index, plan.dock_node
    if node is None or dock is None:
        return False
    return node > dock or (node == dock and state.mode == "towing")


__all__ = ["Step", "TrafficService", "plan_of"]
