"""Resources blocked by an obstacle: nobody is granted them; past a limit, routed around.

The agent reports ``blocked`` (event fields ``what`` and ``since``) when its
protective field has held it longer than its limit; the link-facing service calls
``Blockages.on_blocked`` with them and ``on_unblocked`` when the robot drives again
(``TrafficService.blockages``). ``detour`` is the route around, over other lane
colours where the map allows.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from datetime import UTC, datetime

from routing import Route, RouteError
from routing.traffic.allocation import TrafficTable
from server.services.event_bus import EventBus
from server.services.fleet import Fleet
from server.services.floor_plan import FloorPlan

BLOCKED_LIMIT_S = 20.0  # [s] a resource blocked this long is routed around where the map allows


@dataclass
class Blockages:
    table: TrafficTable
    bus: EventBus
    fleet: Fleet
    floor: FloorPlan
    blocked_since: dict[str, datetime] = field(default_factory=dict)

    # The agent reports ``blocked`` (event fields ``what`` and ``since``) when its
    # protective field has held it longer than its limit; the link-facing service
    # calls ``on_blocked`` with them and ``on_unblocked`` when the robot drives again.

    def on_blocked(self, robot_id: str, *, what: str, since: datetime) -> str | None:
        """Mark the resource in front of the robot blocked: nobody else is granted it.

        Returns the resource (None: the robot is on no tape)."""
        resource = self._ahead(robot_id)
        if resource is None:
            return None
        self.table.blocked[resource] = f"{what} (reported by {robot_id})"
        self.blocked_since.setdefault(resource, since)
        self.bus.publish(
            "traffic.blocked",
            {"robot_id": robot_id, "resource": resource, "what": what, "since": since.isoformat()},
        )
        return resource

    def on_unblocked(self, resource: str) -> None:
        self.table.blocked.pop(resource, None)
        self.blocked_since.pop(resource, None)

    def _ahead(self, robot_id: str) -> str | None:
        plan = self.table.plans.get(robot_id)
        if plan is not None and plan.edge < len(plan.edges):
            for step in plan.edges[plan.edge]:
                if step.exit_m > plan.done_m:
                    return step.resource
        pose = self.fleet.live_of(robot_id).pose
        return None if pose is None else self.table.resources.at_xy(pose[0], pose[1])

    def long_blocked(self, *, now: datetime | None = None) -> list[str]:
        now = now or datetime.now(UTC)
        return [
            r
            for r, since in self.blocked_since.items()
            if (now - since).total_seconds() >= BLOCKED_LIMIT_S
        ]

    def detour(self, robot_id: str, goal: str, *, towing: bool) -> Route | None:
        """A route from the robot to ``goal`` around every resource blocked longer than
        ``BLOCKED_LIMIT_S``, over other lanes; None if the map has none. Replacing the
        robot's order with it is the caller's (a ride's order marks change with it)."""
        pose = self.fleet.live_of(robot_id).pose
        blocked = self.long_blocked()
        if pose is None or not blocked:
            return None
        avoid = [
            (p.lane_id, p.s_start_m, p.s_end_m)
            for r in blocked
            for p in self.table.resources.resources[r].pieces
        ]
        try:
            return self.floor.planner.plan_from_pose(
                pose[0],
                pose[1],
                goal,
                mode="towing" if towing else "any",
                transfer_cost_m=self.floor.transfer_cost_m,
                yaw_rad=pose[2] if towing else None,
                avoid=avoid,
            )
        except RouteError:
            return None
