"""Making way: a robot standing in another's way, or chosen to break a deadlock, drives aside.

Aside means to the nearest station slot that nobody holds or is heading for, off
the waiting robots' remaining routes and not a pickup a queued ride waits at
(parking first, then destinations, then pickups): one whose whole way is free now if
there is one; else one whose way it may start now (the rest is granted as it comes
free, like any order's); else one whose way only robots standing with no order hold
(it waits for them, so they are sent aside in turn). So on a floor with a robot
parked every few metres the robots in the way move off one after another rather
than each waiting for a way that is free in full, which never comes.

The order is a return order (``return-<robot>-<hex>``): the robot stays idle while
it drives it, but the assigner leaves it alone until it has arrived
(``yielding``), so the same ride does not put it straight back in the way. A robot
in a deadlock with a ride before its pickup first has the ride cancelled (back to
the queue), then drives aside once its order has ended.
"""

from __future__ import annotations

import logging
import math
import time
from collections.abc import Awaitable, Callable
from dataclasses import dataclass, field

from protocol.agent_link import Order
from routing.traffic.allocation import TrafficTable, plan_of
from routing.traffic.resources import ResourceMap
from server.domain.errors import RouteUnavailable
from server.services.floor_plan import FloorPlan
from server.services.order_tracking import new_order_id, return_order

log = logging.getLogger("towfleet.dispatcher")
CANDIDATES = 8  # nearest stations (straight-line) whose routes are planned per attempt
FREE, STARTS, BEHIND_STANDERS = 0, 1, 2  # how a way aside can be driven now, best first
# where a robot waits best, first: parking, then where rides end, then where they start
PARK_RANK = {"depot": 0, "charger": 0, "destination": 1, "pickup": 2}
RETRY_S = 5.0  # [s] between two attempts to move the same robot aside

SendOrder = Callable[[str, Order], Awaitable[bool]]


@dataclass
class Yielding:
    floor: FloorPlan
    resources: ResourceMap
    table: TrafficTable
    send_order: SendOrder | None = None
    yielding: dict[str, str] = field(default_factory=dict)  # robot -> its aside order's id
    pending: dict[str, set[str]] = field(default_factory=dict)  # robot -> resources to avoid
    wanted: set[str] = field(default_factory=set)  # stations queued rides wait at: kept free
    stuck: set[str] = field(default_factory=set)  # robots that found no way aside last time
    _tried: dict[str, float] = field(default_factory=dict)

    def ended(self, robot_id: str, order_id: str | None) -> bool:
        """The robot's order ended; True if it must now drive aside (``pending``)."""
        if order_id is not None and self.yielding.get(robot_id) == order_id:
            del self.yielding[robot_id]
        return robot_id in self.pending

    async def aside(
        self, robot_id: str, pose: tuple[float, float] | None, avoid: set[str]
    ) -> str | None:
        """Send ``robot_id`` to a free station slot off ``avoid``; the station, or None."""
        now = time.monotonic()
        if (
            pose is None
            or self.send_order is None
            or now - self._tried.get(robot_id, -1e9) < RETRY_S
        ):
            return None
        self._tried[robot_id] = now
        self.pending.pop(robot_id, None)
        choice = self._choose(robot_id, pose, avoid)
        if choice is None:
            log.info("traffic: robot %s cannot make way: no free slot it can reach now", robot_id)
            self.stuck.add(robot_id)
            return None
        self.stuck.discard(robot_id)
        station, order = choice
        self.yielding[robot_id] = order.order_id
        if not await self.send_order(robot_id, order):
            del self.yielding[robot_id]
            return None
        log.info("traffic: robot %s makes way, to %s", robot_id, station)
        return station

    def _choose(
        self, robot_id: str, pose: tuple[float, float], avoid: set[str]
    ) -> tuple[str, Order] | None:
        """The nearest free slot whose way is free now; failing that, the one with the
        best start (``_standing``): a way it may start now, or one held only by robots
        standing with no order, which are sent aside in turn. Parking slots (depot,
        chargers) come first, then destinations, then pickups, never a pickup a queued
        ride waits at (a robot parked in a row of pickups closes the row)."""
        taken = {r for rid, held in self.table.holds.items() if rid != robot_id for r in held}
        taken |= {p.final for rid, p in self.table.plans.items() if rid != robot_id and p.final}
        here = self.resources.at_xy(*pose)
        stations = sorted(
            self.floor.hospital.stations, key=lambda s: math.dist(pose, (s.pose.x, s.pose.y))
        )
        stations.sort(key=lambda s: PARK_RANK.get(s.kind, len(PARK_RANK)))  # stable: nearest
        tried = 0
        best: tuple[int, str, Order] | None = None
        for st in stations:
            slot = self.resources.at_xy(st.pose.x, st.pose.y)
            if slot is None or slot == here or slot in taken or slot in avoid:
                continue
            if st.name in self.wanted:
                continue
            tried += 1
            if tried > CANDIDATES:
                break
            try:
                route = self.floor.route_from_pose(pose[0], pose[1], st.name, mode="any")
            except RouteUnavailable:
                continue
            order = return_order(
                self.floor.hospital, order_id=new_order_id("return", robot_id), route=route
            )
            rank = self._standing(robot_id, order)
            if rank == FREE:
                return st.name, order
            if rank is not None and (best is None or rank < best[0]):
                best = (rank, st.name, order)
        return None if best is None else best[1:]

    def _standing(self, robot_id: str, order: Order) -> int | None:
        """How well the way of ``order`` can be driven now: ``FREE`` in full, ``STARTS``
        (the first edges are granted, the rest waits for other robots), ``BEHIND_STANDERS``
        (nothing yet, only robots standing with no order in the way); None otherwise
        (an obstacle, or a robot with an order of its own holds the start)."""
        grant = self.table.trial(robot_id, plan_of(order, self.resources, urgent=False))
        why = grant.refusal
        if why is None:
            return FREE
        if not why.by:
            return None  # blocked by an obstacle: no way through it
        if grant.released_edges > 0:
            return STARTS
        if all(rid not in self.table.plans for rid in why.by):
            return BEHIND_STANDERS
        return None
