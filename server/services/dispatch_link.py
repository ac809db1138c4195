"""Sending orders and instant actions over the agent link without letting a drop escape."""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING

from protocol.agent_link import InstantAction, Order
from server.link.errors import AgentNotConnected
from server.services.fleet import Fleet
from server.services.metrics import Metrics

if TYPE_CHECKING:
    from server.services.traffic import TrafficService

log = logging.getLogger("towfleet.dispatcher")


def route_summary(order: Order) -> list[dict[str, object]]:
    """The order's edges as the dashboard draws them: lane, colour, points."""
    return [
        {"lane_id": e.lane_id, "color": e.color, "points": [list(p) for p in e.trajectory]}
        for e in order.edges
    ]


class OrderSender:
    def __init__(self, fleet: Fleet, metrics: Metrics) -> None:
        self.fleet = fleet
        self.metrics = metrics
        self.traffic: TrafficService | None = None  # set: orders go out with their base only

    async def order(self, robot_id: str, order: Order, *, urgent: bool = False) -> bool:
        """True if the order left for the agent; False if the robot has no open link.

        With traffic management on, the order goes out released only as far as the
        robot holds reservations (``server.services.traffic``)."""
        if self.fleet.link is None or not self.fleet.connected(robot_id):
            return False
        if self.traffic is not None:
            order = await self.traffic.shape(robot_id, order, urgent=urgent)
        return await self.send_as_is(robot_id, order)

    async def send_as_is(self, robot_id: str, order: Order) -> bool:
        """Send ``order`` unchanged (an order update of the traffic manager)."""
        if self.fleet.link is None or not self.fleet.connected(robot_id):
            return False
        try:
            await self.fleet.link.send_order(robot_id, order)
        except AgentNotConnected:
            return False
        self.metrics.orders_sent.inc()
        self.fleet.live_of(robot_id).route = route_summary(order)
        return True

    async def action(self, robot_id: str, action: InstantAction) -> bool:
        if self.fleet.link is None or not self.fleet.connected(robot_id):
            return False
        try:
            await self.fleet.link.send_instant_action(robot_id, action)
        except AgentNotConnected:
            return False
        return True
