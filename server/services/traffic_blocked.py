"""Resources blocked by an obstacle: nobody is granted them; past a limit, routed around.

The agent reports ``blocked`` (event fields ``what`` and ``since``) when its
protective field has held it longer than its limit; the link-facing service calls
``Blockages.on_blocked`` with them and ``on_unblocked`` when the robot drives again
(``TrafficService.blockages``). The resource in front of the robot is then granted to
nobody who does not stand in it already, and the stretch of tape ahead of the robot
in it (where the obstacle is) is what a way round must avoid: ``detour`` plans it,
over other lane colours where the map allows (``server.services.traffic_reroute``
replaces the orders). A robot routed round its obstacle no longer sees it, so its
``unblocked`` does not clear the resource at once: the obstacle is taken to stay
``KEEP_AFTER_DETOUR_S``, until the next robot to meet it reports it again.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from datetime import UTC, datetime

import numpy as np

from routing import Route, RouteError
from routing.traffic.allocation import TrafficTable
from routing.traffic.resources import BUNDLE_M, Piece, Step
from server.services.event_bus import EventBus
from server.services.fleet import Fleet
from server.services.floor_plan import FloorPlan

BLOCKED_LIMIT_S = 20.0  # [s] a resource blocked this long is routed around where the map allows
KEEP_AFTER_DETOUR_S = 120.0  # [s] a blockage its reporter was routed round is kept this long
AHEAD_MARGIN_M = 0.3  # [m] the stretch to avoid starts this far in front of the robot

Stretch = tuple[str, float, float]  # (lane id, s from, s to) [m]


@dataclass
class Blockages:
    table: TrafficTable
    bus: EventBus
    fleet: Fleet
    floor: FloorPlan
    blocked_since: dict[str, datetime] = field(default_factory=dict)
    stretches: dict[str, list[Stretch]] = field(default_factory=dict)  # resource -> to avoid
    detoured: dict[str, float] = field(default_factory=dict)  # resource -> kept until [mono s]

    def on_blocked(self, robot_id: str, *, what: str, since: datetime) -> str | None:
        """Mark the resource in front of the robot blocked: nobody else is granted it.

        Returns the resource (None: the robot is on no tape)."""
        ahead = self._ahead(robot_id)
        if ahead is None:
            return None
        resource, stretch = ahead
        self.table.blocked[resource] = f"{what} (reported by {robot_id})"
        self.blocked_since.setdefault(resource, since)
        self.stretches[resource] = stretch
        self.detoured.pop(resource, None)
        self.bus.publish(
            "traffic.blocked",
            {"robot_id": robot_id, "resource": resource, "what": what, "since": since.isoformat()},
        )
        return resource

    def on_unblocked(self, resource: str) -> None:
        """The reporter drives on; a blockage it was routed round stays a while (module doc)."""
        if resource in self.detoured:
            return
        self._clear(resource)

    def routed_round(self, resource: str) -> None:
        self.detoured[resource] = time.monotonic() + KEEP_AFTER_DETOUR_S

    def expire(self) -> None:
        now = time.monotonic()
        for resource in [r for r, until in self.detoured.items() if until <= now]:
            self._clear(resource)

    def _clear(self, resource: str) -> None:
        self.table.blocked.pop(resource, None)
        self.blocked_since.pop(resource, None)
        self.stretches.pop(resource, None)
        self.detoured.pop(resource, None)

    def _ahead(self, robot_id: str) -> tuple[str, list[Stretch]] | None:
        pose = self.fleet.live_of(robot_id).pose
        plan = self.table.plans.get(robot_id)
        if plan is not None and plan.edge < len(plan.edges):
            for step in plan.edges[plan.edge]:
                if step.exit_m > plan.done_m:
                    return step.resource, self._in_front(step, pose)
        if pose is None:
            return None
        resource = self.table.resources.at_xy(pose[0], pose[1])
        return None if resource is None else (resource, self._whole(resource))

    def _whole(self, resource: str) -> list[Stretch]:
        return [(p.lane_id, p.s_start_m, p.s_end_m) for p in self._pieces(resource)]

    def _pieces(self, resource: str) -> tuple[Piece, ...]:
        return self.table.resources.resources[resource].pieces

    def _in_front(self, step: Step, pose: tuple[float, ...] | None) -> list[Stretch]:
        """The resource's pieces from just in front of the robot on, in its driving
        direction (the whole of each piece the robot is not beside)."""
        if pose is None:
            return self._whole(step.resource)
        out: list[Stretch] = []
        xy = np.array(pose[:2])
        for p in self._pieces(step.resource):
            gap, s, _ = self.table.resources.geometry[p.lane_id].project(xy)
            if abs(gap) > BUNDLE_M or not p.s_start_m <= s <= p.s_end_m:
                out.append((p.lane_id, p.s_start_m, p.s_end_m))
            elif step.direction * p.sign > 0:  # driving along the tape's polyline
                out.append((p.lane_id, min(p.s_end_m, s + AHEAD_MARGIN_M), p.s_end_m))
            else:
                out.append((p.lane_id, p.s_start_m, max(p.s_start_m, s - AHEAD_MARGIN_M)))
        return [(lane, a, b) for lane, a, b in out if b > a]

    def long_blocked(self, *, now: datetime | None = None) -> list[str]:
        now = now or datetime.now(UTC)
        return [
            r
            for r, since in self.blocked_since.items()
            if (now - since).total_seconds() >= BLOCKED_LIMIT_S
        ]

    def avoid(self) -> list[Stretch]:
        """The stretches a way round must not drive: where the long blockages are."""
        return [s for r in self.long_blocked() for s in self.stretches.get(r, self._whole(r))]

    def detour(self, robot_id: str, goal: str, *, towing: bool) -> Route | None:
        """A route from the robot to ``goal`` around every resource blocked longer than
        ``BLOCKED_LIMIT_S``, over other lanes; None if the map has none. Replacing the
        robot's order with it is the caller's (a ride's order marks change with it)."""
        pose = self.fleet.live_of(robot_id).pose
        avoid = self.avoid()
        if pose is None or not avoid:
            return None
        return self.around(pose, goal, towing=towing, avoid=avoid)

    def around(
        self, pose: tuple[float, ...], goal: str, *, towing: bool, avoid: list[Stretch]
    ) -> Route | None:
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
