"""Sending idle robots home after a ride: back to the depot, or a free spot next to it.

After the undock a robot is idle where it delivered the patient. Every
dispatcher pass runs this after assignment and charging, so a queued ride takes
the robot straight from where it stands and a robot below the charge threshold
goes to a free charger instead. Every other idle, connected robot that a ride
has just released (its last transition, in the audit log, is busy -> idle: the
ride completed, failed or was cancelled) and that stands away from home gets a
return order to the nearest free home station: a depot first; a free charger
(parked, not charging) when every depot spot is taken; the nearest depot if
all are. A robot that connects, resumes or leaves a fault away from home
stays where the operator has it.

The robot stays idle while it drives home: the next assignment takes it from
wherever it is on the way, and the ride order replaces the return order on the
agent (``MissionExecutor.accept_order`` ends the run home and starts the ride
from where the robot stands). A return is sent once per idle spell: a robot
that refuses it (a patient still on board after a cancel) is not asked again
until it has been busy. After a dispatcher restart a robot on its way home may
get a fresh return order, which replaces its own.
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from datetime import datetime

from sqlalchemy import select

from protocol.states import RobotStatus
from server.db.models import AuditEntry, Robot
from server.db.session import Database
from server.domain.errors import RouteUnavailable
from server.services.dispatch_link import OrderSender
from server.services.fleet import Fleet
from server.services.floor_plan import FloorPlan
from server.services.order_tracking import new_order_id, return_order

log = logging.getLogger("towfleet.dispatcher")
AT_HOME_M = 1.0  # [m] a robot this close to a depot or charger pose is home
HOME_KINDS = ("depot", "charger")  # preferred in this order
B = RobotStatus


@dataclass(frozen=True, slots=True)
class ReturnTrip:
    """A return order sent to ``robot_id`` (``order_id`` None: no route, not sent)."""

    robot_id: str
    station: str
    order_id: str | None


class Homing:
    def __init__(
        self, *, db: Database, floor: FloorPlan, fleet: Fleet, sender: OrderSender
    ) -> None:
        self.db = db
        self.floor = floor
        self.fleet = fleet
        self.sender = sender
        self.trips: dict[str, ReturnTrip] = {}  # robot id -> its return of this idle spell
        self._settled: dict[str, datetime] = {}  # robot id -> row version owing no return
        hospital = floor.hospital
        self.homes = [s for kind in HOME_KINDS for s in hospital.stations if s.kind == kind]

    async def idle_ids(self) -> set[str]:
        """The robots idle now (read before an assignment pass, see ``run_pass``)."""
        return {r.id for r in await self._robots() if self._idle(r)}

    async def run_pass(self, *, candidates: set[str] | None = None) -> list[ReturnTrip]:
        """Send idle robots a ride released away from home back; the trips sent this pass.

        ``candidates``: the robots idle before the assignment pass that just ran; a
        robot freed since then is first offered to the queue on the next pass.
        """
        robots = await self._robots()
        idle = [r for r in robots if self._idle(r)]
        idle_ids = {r.id for r in idle}
        for robot_id in [r for r in self.trips if r not in idle_ids]:
            del self.trips[robot_id]  # busy, charging, paused or gone: a new spell later
        taken = self._taken(robots)
        sent = []
        for robot in idle:
            pose = self.fleet.pose_of(robot)
            assert pose is not None  # _idle
            if candidates is not None and robot.id not in candidates:
                continue
            if robot.id in self.trips or self.home_at(pose[0], pose[1]) is not None:
                continue
            if not self._reported_since(robot) or not await self._released_by_a_ride(robot):
                continue
            try:
                trip = await self._send_home(robot, pose, taken)
            except Exception:  # one robot's bad data must not keep the others from home
                log.exception("robot %s not sent home", robot.id)
                continue
            if trip is not None:
                self.trips[robot.id] = trip
                taken.add(trip.station)
                if trip.order_id is not None:
                    sent.append(trip)
        return sent

    def _reported_since(self, robot: Robot) -> bool:
        """A state came after the row's last change: its pose is where the ride left it."""
        live = self.fleet.live.get(robot.id)
        seen = live.last_seen_at if live is not None else None
        return seen is not None and seen > robot.updated_at

    async def _robots(self) -> list[Robot]:
        async with self.db.read() as session:
            return list((await session.scalars(select(Robot).order_by(Robot.id))).all())

    async def _released_by_a_ride(self, robot: Robot) -> bool:
        """True if the robot's last transition is busy -> idle (cached per row version)."""
        if self._settled.get(robot.id) == robot.updated_at:
            return False
        async with self.db.read() as session:
            row = (
                await session.execute(
                    select(AuditEntry.from_status, AuditEntry.to_status)
                    .where(AuditEntry.entity == "robot", AuditEntry.entity_id == robot.id)
                    .order_by(AuditEntry.id.desc())
                    .limit(1)
                )
            ).first()
        released = row is not None and tuple(row) == (B.BUSY.value, B.IDLE.value)
        if not released:
            self._settled[robot.id] = robot.updated_at
        return released

    def _idle(self, robot: Robot) -> bool:
        return (
            robot.status == B.IDLE.value
            and robot.ride_id is None
            and self.fleet.connected(robot.id)
            and self.fleet.pose_of(robot) is not None
        )

    def home_at(self, x_m: float, y_m: float) -> str | None:
        """The home station within ``AT_HOME_M`` of (x, y), if any."""
        for station in self.homes:
            if math.hypot(station.pose.x - x_m, station.pose.y - y_m) <= AT_HOME_M:
                return station.name
        return None

    def _taken(self, robots: list[Robot]) -> set[str]:
        """Home stations held: a robot stands there, charges there or is on its way there."""
        taken = {r.charger for r in robots if r.charger}
        taken |= {trip.station for trip in self.trips.values()}
        for robot in robots:
            pose = self.fleet.pose_of(robot)
            if pose is not None and (home := self.home_at(pose[0], pose[1])) is not None:
                taken.add(home)
        return taken

    def _goal(self, x_m: float, y_m: float, taken: set[str]) -> str | None:
        """The nearest free depot, else the nearest free charger, else the nearest depot."""
        for kind in HOME_KINDS:
            options = [
                (self.floor.distance_from_pose_m(x_m, y_m, s.name), s.name)
                for s in self.homes
                if s.kind == kind and s.name not in taken
            ]
            reachable = [o for o in options if math.isfinite(o[0])]
            if reachable:
                return min(reachable)[1]
        depots = [
            (self.floor.distance_from_pose_m(x_m, y_m, s.name), s.name)
            for s in self.homes
            if s.kind == "depot"
        ]
        reachable = [o for o in depots if math.isfinite(o[0])]
        return min(reachable)[1] if reachable else None

    async def _send_home(
        self, robot: Robot, pose: tuple[float, float, float], taken: set[str]
    ) -> ReturnTrip | None:
        station = self._goal(pose[0], pose[1], taken)
        if station is None:
            log.info("robot %s stays where it is: no depot or charger is reachable", robot.id)
            return ReturnTrip(robot.id, "", None)
        try:
            route = self.floor.route_from_pose(pose[0], pose[1], station, mode="any")
        except RouteUnavailable as exc:
            log.info("robot %s not sent home to %s: %s", robot.id, station, exc.reason)
            return ReturnTrip(robot.id, station, None)
        order_id = new_order_id("return", robot.id)
        order = return_order(self.floor.hospital, order_id=order_id, route=route)
        if not await self.sender.order(robot.id, order):
            return None  # the link dropped: try again on a later pass
        log.info("robot %s returning to %s (order %s)", robot.id, station, order_id)
        return ReturnTrip(robot.id, station, order_id)
