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

Deadlocks: the wait-for graph (robot -> robots holding what it waits for) is
checked on every pass; in a cycle the robot with the least claim to go on (no
patient on board, not urgent, last by id) yields: its order is cancelled (a ride
before pickup goes back to the queue) and it stands where it is.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field

from sqlalchemy import delete, select

from protocol.agent_link import Order, State
from routing import Route
from routing.orders import with_base
from routing.traffic.allocation import Grant, Plan, TrafficTable, find_cycle
from routing.traffic.resources import ResourceMap, Step
from server.db.models import TrafficHold, TrafficPlan
from server.db.session import Database
from server.services.event_bus import EventBus
from server.services.fleet import Fleet

log = logging.getLogger("towfleet.dispatcher")
CLEAR_M = 1.6  # [m] a resource is left once the robot is this far past it (robot + chair)
ADOPT_S = 10.0  # [s] an order the robot's states never show in this long is dropped
UNRESOLVED_S = 30.0  # [s] a deadlock still there this long after its resolution is unresolved
STAND_MOVE_M = 0.2  # [m] a standing robot's resource is looked up again after this move

Send = Callable[[str, Order], Awaitable[bool]]
Cancel = Callable[[str, str, str], Awaitable[bool]]


@dataclass
class TrafficFigures:
    waits_s: list[float] = field(default_factory=list)
    detected: int = 0
    resolved: int = 0
    unresolved: int = 0


def plan_of(order: Order, resources: ResourceMap, *, urgent: bool) -> Plan:
    edges = [resources.steps(e.lane_id, e.start_s_m, e.end_s_m, e.direction) for e in order.edges]
    last = order.nodes[-1].position
    towing = bool(order.edges) and order.edges[-1].drive_mode == "towing"
    return Plan(edges, resources.at(last.lane_id, last.s_m), urgent=urgent, towing=towing)


class TrafficService:
    def __init__(self, *, db: Database, bus: EventBus, fleet: Fleet, resources: ResourceMap):
        self.db = db
        self.bus = bus
        self.fleet = fleet
        self.resources = resources
        self.table = TrafficTable(resources)
        self.orders: dict[str, Order] = {}
        self.sent_at: dict[str, float] = {}
        self.waiting_since: dict[str, float] = {}
        self.figures = TrafficFigures()
        self.send: Send | None = None
        self.cancel: Cancel | None = None
        self._stand_at: dict[str, tuple[float, float]] = {}
        self._cycles: dict[frozenset[str], float] = {}

    # -- orders ---------------------------------------------------------------------------

    async def shape(self, robot_id: str, order: Order, *, urgent: bool = False) -> Order:
        """``order`` with its base released as far as is free; reservations stored first."""
        plan = plan_of(order, self.resources, urgent=urgent)
        grant = self.table.admit(robot_id, plan)
        self.orders[robot_id] = order
        self.sent_at[robot_id] = time.monotonic()
        self._note_wait(robot_id, grant)
        await self.persist([robot_id])
        return with_base(order, grant.released_edges, order_update_id=order.order_update_id)

    def passes_occupied(self, robot_id: str, route: Route) -> str | None:
        """The first slot or junction on ``route`` held by another robot standing or
        parking there (its order ends in it); None if the route is clear of them."""
        finals = {p.final: rid for rid, p in self.table.plans.items() if p.final}
        for leg in route.legs:
            for step in self.resources.steps(
                leg.lane_id, leg.start_s_m, leg.end_s_m, leg.direction
            ):
                if not self.resources.resources[step.resource].exclusive:
                    continue
                for rid, held in self.table.holds.items():
                    if rid != robot_id and held.get(step.resource) == 0:
                        return f"{step.resource} (robot {rid} stands there)"
                if finals.get(step.resource, robot_id) != robot_id:
                    return f"{step.resource} (robot {finals[step.resource]} stops there)"
        return None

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
        order = self.orders.get(robot_id)
        if order is None:
            self._stand(robot_id, state.pose.x_m, state.pose.y_m)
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
        if gone:
            await self.persist([robot_id])
            await self.reconsider()

    async def _end(self, robot_id: str, state: State) -> None:
        self.orders.pop(robot_id, None)
        self._stand_at.pop(robot_id, None)
        self._stand(robot_id, state.pose.x_m, state.pose.y_m)
        self._note_wait(robot_id, None)
        await self.persist([robot_id])
        await self.reconsider()

    def _stand(self, robot_id: str, x_m: float, y_m: float) -> None:
        last = self._stand_at.get(robot_id)
        if last is not None and math.dist(last, (x_m, y_m)) < STAND_MOVE_M:
            return
        self._stand_at[robot_id] = (x_m, y_m)
        self.table.stand(robot_id, self.resources.at_xy(x_m, y_m))

    async def reconsider(self) -> None:
        """Grant the waiting robots what has come free (urgent first), then look for deadlocks."""
        waiting = sorted(self.table.waits, key=lambda r: (not self.table.plans[r].urgent, r))
        for robot_id in waiting:
            plan = self.table.plans.get(robot_id)
            if plan is None:
                continue
            before = plan.released_edges
            grant = self.table.extend(robot_id)
            self._note_wait(robot_id, grant)
            if grant.released_edges > before:
                await self._release(robot_id, grant.released_edges)
        await self._deadlocks()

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
        now = time.monotonic()
        cycle = find_cycle(self.table.wait_for())
        live = set()
        if cycle is not None:
            key = frozenset(cycle)
            live.add(key)
            if key not in self._cycles:
                self._cycles[key] = now
                self.figures.detected += 1
                log.warning("traffic deadlock: %s", " -> ".join(cycle))
                self.bus.publish("traffic.deadlock", {"robots": cycle})
                await self._yield(self._victim(cycle))
        for key, since in list(self._cycles.items()):
            if key in live:
                if since >= 0 and now - since > UNRESOLVED_S:
                    self.figures.unresolved += 1
                    self._cycles[key] = -1.0  # counted once
            else:
                if since >= 0:
                    self.figures.resolved += 1
                del self._cycles[key]

    def _victim(self, cycle: list[str]) -> str:
        def claim(robot_id: str) -> tuple[bool, bool, str]:
            plan = self.table.plans.get(robot_id)
            return (plan is not None and plan.towing, plan is not None and plan.urgent, robot_id)

        return min(cycle, key=lambda r: (claim(r)[0], claim(r)[1], [-ord(c) for c in r]))

    async def _yield(self, robot_id: str) -> None:
        order = self.orders.get(robot_id)
        plan = self.table.plans.get(robot_id)
        if order is None or plan is None or plan.towing or self.cancel is None:
            return
        log.warning("traffic: robot %s yields, order %s cancelled", robot_id, order.order_id)
        await self.cancel(robot_id, order.order_id, "yielding to break a traffic deadlock")

    # -- persistence ----------------------------------------------------------------------

    async def persist(self, robot_ids: list[str]) -> None:
        async with self.db.write() as session:
            for robot_id in robot_ids:
                await session.execute(delete(TrafficHold).where(TrafficHold.robot_id == robot_id))
                await session.execute(delete(TrafficPlan).where(TrafficPlan.robot_id == robot_id))
                for resource, direction in self.table.holds.get(robot_id, {}).items():
                    session.add(
                        TrafficHold(robot_id=robot_id, resource=resource, direction=direction)
                    )
                order, plan = self.orders.get(robot_id), self.table.plans.get(robot_id)
                if order is not None and plan is not None:
                    session.add(
                        TrafficPlan(
                            robot_id=robot_id,
                            order_id=order.order_id,
                            order_update_id=order.order_update_id,
                            released_edges=plan.released_edges,
                            urgent=int(plan.urgent),
                            order_json=order.model_dump_json(),
                        )
                    )

    async def restore(self) -> int:
        """Read back the stored plans and holds; returns how many robots hold something."""
        async with self.db.read() as session:
            plans = (await session.scalars(select(TrafficPlan))).all()
            holds = (await session.scalars(select(TrafficHold))).all()
        for row in plans:
            order = Order.model_validate_json(row.order_json)
            plan = plan_of(order, self.resources, urgent=bool(row.urgent))
            plan.released_edges = row.released_edges
            self.table.plans[row.robot_id] = plan
            self.orders[row.robot_id] = order
            self.sent_at[row.robot_id] = time.monotonic()
        for h in holds:
            if h.resource in self.resources.resources:
                self.table.holds.setdefault(h.robot_id, {})[h.resource] = h.direction
        for robot_id in self.table.plans:
            self.table.holds.setdefault(robot_id, {})
            self.table.extend(robot_id)  # only notes the waits: the base is the stored one
        return len(self.table.holds)

    # -- what the API shows ---------------------------------------------------------------

    def snapshot(self) -> dict[str, object]:
        now = time.monotonic()
        return {
            "reservations": [
                {
                    "robot_id": h.robot_id,
                    "resource": h.resource,
                    "direction": h.direction,
                    "kind": self.resources.resources[h.resource].kind,
                    "outline": [list(p) for p in self.resources.resources[h.resource].outline],
                }
                for h in self.table.all_holds()
            ],
            "waits": [
                {
                    "robot_id": rid,
                    "resource": w.resource,
                    "blocked_by": list(w.by),
                    "reason": w.reason,
                    "waiting_s": round(now - self.waiting_since.get(rid, now), 1),
                }
                for rid, w in sorted(self.table.waits.items())
            ],
            "blocked": [
                {"resource": r, "what": what} for r, what in sorted(self.table.blocked.items())
            ],
            "deadlocks": {
                "detected": self.figures.detected,
                "resolved": self.figures.resolved,
                "unresolved": self.figures.unresolved,
            },
            "waits_completed": len(self.figures.waits_s),
            "wait_mean_s": _mean(self.figures.waits_s),
            "wait_p95_s": _p95(self.figures.waits_s),
        }


def _mean(values: list[float]) -> float:
    return round(sum(values) / len(values), 2) if values else 0.0


def _p95(values: list[float]) -> float:
    if not values:
        return 0.0
    ordered = sorted(values)
    return round(ordered[min(len(ordered) - 1, math.ceil(0.95 * len(ordered)) - 1)], 2)


__all__ = ["Step", "TrafficService", "plan_of"]
