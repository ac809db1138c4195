"""Routing round an obstacle: orders whose way runs into a resource blocked longer than
``BLOCKED_LIMIT_S`` (``server.services.traffic_blocked``) are replaced by the way round.

Every traffic pass looks at the robots with an order; one whose remaining way enters
a long-blocked resource is re-planned from where it stands to the same goal, over
other lane colours where the map allows, avoiding the stretch where the obstacle is:

- a ride before its pickup: a new ride order (the way to the pickup round the
  obstacle, then the towing route, round it too where it passed);
- a ride while towing: a towing order from the robot's pose to the destination
  (a towed patient is never pivoted: the way round must set off the way it faces);
- a return or charge order: the same kind of order to the same station.

The new order (a fresh order id) replaces the old one on the agent; a ride's stored
order and its dock and undock marks change with it in one transaction, before it
is sent. Where the map has no way round, nothing changes: the robot waits in front
of the obstacle, and staff see it ``blocked`` (the robot's view and
``GET /api/v1/traffic``) until the obstacle is gone.
"""

from __future__ import annotations

import logging
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field

from sqlalchemy import select

from protocol.agent_link import Order
from routing import Route
from routing.traffic.allocation import TrafficTable
from server.db.models import Ride
from server.db.session import Database
from server.services.event_bus import EventBus
from server.services.floor_plan import FloorPlan
from server.services.order_tracking import (
    charge_order,
    new_order_id,
    return_order,
    ride_order,
    set_order,
    towing_resume_order,
)
from server.services.traffic_blocked import Blockages, Stretch
from server.services.unit_of_work import unit_of_work

log = logging.getLogger("towfleet.dispatcher")
REPLAN_AGAIN_S = 10.0  # [s] a robot whose way could not be re-planned is tried again after this

SendOrder = Callable[[str, Order, bool], Awaitable[bool]]


@dataclass
class Rerouting:
    db: Database
    bus: EventBus
    floor: FloorPlan
    table: TrafficTable
    blockages: Blockages
    orders: dict[str, Order]  # the traffic manager's: robot -> its order as sent
    send_order: SendOrder | None = None
    renamed: Callable[[str, str, str], None] | None = None  # (robot, old id, new id)
    _tried: dict[str, float] = field(default_factory=dict)

    async def run(self) -> list[str]:
        """Re-plan every order that runs into a long blockage; the robots re-routed."""
        self.blockages.expire()
        blocked = set(self.blockages.long_blocked())
        if not blocked or self.send_order is None:
            return []
        now = time.monotonic()
        done = []
        for robot_id in sorted(self.table.plans):
            order = self.orders.get(robot_id)
            if order is None or not self._ahead(robot_id) & blocked:
                continue
            if now - self._tried.get(robot_id, -1e9) < REPLAN_AGAIN_S:
                continue
            self._tried[robot_id] = now
            hit = self._ahead(robot_id) & blocked
            if await self._replace(robot_id, order):
                done.append(robot_id)
                for resource in hit:
                    self.blockages.routed_round(resource)
        return done

    def _ahead(self, robot_id: str) -> set[str]:
        """The resources still in front of the robot on its order."""
        plan = self.table.plans[robot_id]
        out: set[str] = set()
        for k in range(plan.edge, len(plan.edges)):
            out |= {s.resource for s in plan.edges[k] if k > plan.edge or s.exit_m > plan.done_m}
        return out

    async def _replace(self, robot_id: str, order: Order) -> bool:
        plan = self.table.plans[robot_id]
        edge = order.edges[min(plan.edge, len(order.edges) - 1)] if order.edges else None
        towing = edge is not None and edge.drive_mode == "towing"
        kind = order.order_id.split("-", 1)[0]
        if kind == "ride":
            return await self._replace_ride(robot_id, order, towing=towing, urgent=plan.urgent)
        goal = order.nodes[-1].station
        route = None if goal is None else self.blockages.detour(robot_id, goal, towing=False)
        if route is None or kind not in ("return", "charge"):
            self._no_way(robot_id, goal)
            return False
        build = return_order if kind == "return" else charge_order
        new = build(self.floor.hospital, order_id=new_order_id(kind, robot_id), route=route)
        return await self._send(robot_id, order, new, urgent=plan.urgent)

    async def _replace_ride(
        self, robot_id: str, order: Order, *, towing: bool, urgent: bool
    ) -> bool:
        async with self.db.read() as session:
            ride = await session.scalar(select(Ride).where(Ride.order_id == order.order_id))
        if ride is None:
            return False
        new = self._ride_order(robot_id, ride, towing=towing)
        if new is None:
            self._no_way(robot_id, ride.destination if towing else ride.pickup)
            return False
        async with unit_of_work(self.db, self.bus) as unit:
            stored = await unit.session.get(Ride, ride.id, with_for_update=unit.locks_rows)
            if stored is None or stored.order_id != order.order_id:
                return False  # the ride moved on meanwhile (cancelled, finished)
            set_order(stored, new)
        return await self._send(robot_id, order, new, urgent=urgent)

    def _ride_order(self, robot_id: str, ride: Ride, *, towing: bool) -> Order | None:
        order_id = new_order_id("ride", ride.id)
        if towing:
            route = self.blockages.detour(robot_id, ride.destination, towing=True)
            if route is None:
                return None
            return towing_resume_order(self.floor.hospital, order_id=order_id, towing=route)
        to_pickup = self.blockages.detour(robot_id, ride.pickup, towing=False)
        if to_pickup is None:
            return None
        tow = self._towing_round(ride.pickup, ride.destination, self.blockages.avoid())
        if tow is None:
            return None
        return ride_order(
            self.floor.hospital,
            order_id=order_id,
            to_pickup=to_pickup,
            towing=tow,
            wheelchair_model=ride.wheelchair_model,
        )

    def _towing_round(self, pickup: str, destination: str, avoid: list[Stretch]) -> Route | None:
        """The towing route, round the obstacle where the usual one meets it."""
        usual = self.floor.route(pickup, destination, mode="towing")
        if not any(_overlaps(leg.lane_id, leg.start_s_m, leg.end_s_m, avoid) for leg in usual.legs):
            return usual
        p = self.floor.hospital.station(pickup).pose
        return self.blockages.around((p.x, p.y, p.yaw_rad), destination, towing=True, avoid=avoid)

    async def _send(self, robot_id: str, old: Order, new: Order, *, urgent: bool) -> bool:
        assert self.send_order is not None
        if self.renamed is not None:
            self.renamed(robot_id, old.order_id, new.order_id)
        if not await self.send_order(robot_id, new, urgent):
            return False
        log.warning(
            "traffic: robot %s routed round a blocked stretch: order %s replaces %s",
            robot_id,
            new.order_id,
            old.order_id,
        )
        self.bus.publish(
            "traffic.rerouted",
            {"robot_id": robot_id, "order_id": new.order_id, "replaces": old.order_id},
        )
        return True

    def _no_way(self, robot_id: str, goal: str | None) -> None:
        log.info("traffic: robot %s waits at a blocked stretch: no way round to %s", robot_id, goal)


def _overlaps(lane_id: str, a_m: float, b_m: float, avoid: list[Stretch]) -> bool:
    lo, hi = min(a_m, b_m), max(a_m, b_m)
    return any(lane == lane_id and s0 < hi and s1 > lo for lane, s0, s1 in avoid)
