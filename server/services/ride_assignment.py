"""The assignment and charging passes: queued rides -> idle robots -> orders on the link.

One pass reads the idle, connected robots; sends those below the charge
threshold to charge; plans the rest against the queue (urgent first, then
oldest) with ``plan_assignments``, routes included, outside any lock; then, in
one short write transaction, re-checks that each robot is still idle and each
ride still queued and attaches them; after the commit it sends the orders. A
robot whose link dropped in between gets its ride back in the queue.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass

from sqlalchemy import select

from protocol.agent_link import Order
from protocol.states import RideStatus, RobotStatus
from routing import Route
from server.db.models import Ride, Robot
from server.db.session import Database
from server.domain.errors import DomainError, RouteUnavailable
from server.services.audit import DISPATCHER_ACTOR
from server.services.charging import needs_charge
from server.services.dispatch_link import OrderSender
from server.services.event_bus import EventBus
from server.services.fleet import Fleet
from server.services.floor_plan import FloorPlan
from server.services.metrics import Metrics
from server.services.order_tracking import new_order_id, ride_order, set_order
from server.services.progress import abort_ride
from server.services.robot_selection import (
    EnergyModel,
    RideNeed,
    RobotCandidate,
    best_robot,
    plan_assignments,
)
from server.services.robots import RobotService
from server.services.traffic import TrafficService
from server.services.transitions import attach_ride
from server.services.unit_of_work import unit_of_work

CHAIR_WAITS = tuple(
    s.value
    for s in (RideStatus.QUEUED, RideStatus.ASSIGNED, RideStatus.TO_PICKUP, RideStatus.DOCKING)
)
log = logging.getLogger("towfleet.dispatcher")
QUEUE_WINDOW = 100  # queued rides looked at per pass (urgent first, oldest first)
STAND_IN_HOPS = 4  # idle robots standing on a ride's way tried in turn as its robot


@dataclass(frozen=True, slots=True)
class Dispatch:
    ride_id: int
    robot_id: str
    order: Order
    wheelchair_model: str | None
    urgent: bool = False


class Assigner:
    def __init__(
        self,
        *,
        db: Database,
        bus: EventBus,
        floor: FloorPlan,
        fleet: Fleet,
        robots: RobotService,
        sender: OrderSender,
        energy: EnergyModel,
        metrics: Metrics,
        charge_below_soc: float,
        traffic: TrafficService | None = None,
    ) -> None:
        self.db = db
        self.bus = bus
        self.floor = floor
        self.fleet = fleet
        self.robots = robots
        self.sender = sender
        self.energy = energy
        self.metrics = metrics
        self.charge_below_soc = charge_below_soc
        self.traffic = traffic

    async def run_pass(self) -> list[Dispatch]:
        start = time.perf_counter()
        idle = await self._idle_robots()
        low = [
            r
            for r in idle
            if needs_charge(self.fleet.soc_of(r), charge_below_soc=self.charge_below_soc)
        ]
        await self._send_low_to_charge(low)
        ready = [r for r in idle if r not in low]
        queue = await self._queue()
        if self.traffic is not None:  # robots making way keep clear of these pickups
            self.traffic.making_way.wanted = {ride.pickup for ride in queue}
        planned = self._plan(ready, queue) if ready else []
        dispatches = await self._commit(planned) if planned else []
        if self.traffic is not None:
            for d in dispatches:  # a robot that stood in the way and took the ride itself
                self.traffic.in_the_way.pop(d.robot_id, None)
            self.traffic.chairs_waiting(await self._chairs_waiting())
            await self.traffic.clear_the_way()
        for d in dispatches:
            if not await self.sender.order(d.robot_id, d.order, urgent=d.urgent):
                await self._requeue(d, "the robot's link dropped before the order was sent")
        self.metrics.assignment_seconds.observe(time.perf_counter() - start)
        return dispatches

    async def _idle_robots(self) -> list[Robot]:
        async with self.db.read() as session:
            query = select(Robot).where(
                Robot.status == RobotStatus.IDLE.value, Robot.ride_id.is_(None)
            )
            rows = (await session.scalars(query.order_by(Robot.id))).all()
        return [
            r
            for r in rows
            if self.fleet.connected(r.id)
            and (self.traffic is None or not self.traffic.busy_making_way(r.id))
            and self.fleet.pose_of(r) is not None
            and self.fleet.soc_of(r) is not None
        ]

    async def _queue(self) -> list[Ride]:
        async with self.db.read() as session:
            query = (
                select(Ride)
                .where(Ride.status == RideStatus.QUEUED.value)
                .order_by(Ride.priority_rank, Ride.id)
                .limit(QUEUE_WINDOW)
            )
            return list((await session.scalars(query)).all())

    async def _chairs_waiting(self) -> dict[str, str]:
        """Pickup -> the robot coming for its chair, for every ride a robot is on its way
        to: staff bring the patient onto the pickup's marks when a robot is sent (until
        then the chair waits beside the tape, out of the way of robots passing)."""
        async with self.db.read() as session:
            query = select(Ride.pickup, Ride.robot_id).where(
                Ride.status.in_(CHAIR_WAITS), Ride.robot_id.is_not(None)
            )
            rows = (await session.execute(query)).all()
        return {str(pickup): str(robot_id) for pickup, robot_id in rows}

    async def _send_low_to_charge(self, robots: list[Robot]) -> None:
        # One at a time: each reads the chargers the previous ones have just taken.
        for robot in robots:
            try:
                await self.robots.send_to_charge(robot.id, actor=DISPATCHER_ACTOR)
            except DomainError as exc:
                log.info("robot %s low on battery, not sent to charge: %s", robot.id, exc.reason)
            except Exception:
                log.exception("robot %s low on battery, not sent to charge", robot.id)

    def _plan(self, robots: list[Robot], rides: list[Ride]) -> list[Dispatch]:
        """Who takes what, with the order each robot will get (no database access)."""
        if not rides:
            return []
        pickups = {ride.pickup for ride in rides}
        candidates = [c for r in robots if (c := self._candidate_or_none(r, pickups)) is not None]
        needs = [
            RideNeed(
                ride.id,
                ride.pickup,
                ride.towing_distance_m or 0.0,
                self.floor.charger_distance_m(ride.destination),
            )
            for ride in rides
        ]
        by_ride = {ride.id: ride for ride in rides}
        poses = {robot.id: self.fleet.pose_of(robot) for robot in robots}
        by_robot = {c.robot_id: c for c in candidates}
        choices = plan_assignments(needs, candidates, self.energy)
        used: set[str] = set()  # robots given a ride in this pass
        planned = []
        for choice, need in (
            (c, next(n for n in needs if n.ride_id == c.ride_id)) for c in choices
        ):
            robot_id, seen = choice.robot_id, {choice.robot_id}
            if robot_id in used:
                continue  # it stood on an earlier ride's way and took that one
            for _ in range(STAND_IN_HOPS):
                ride, pose = by_ride[choice.ride_id], poses[robot_id]
                assert pose is not None
                outcome = self._dispatch(ride, robot_id, pose)
                if isinstance(outcome, Dispatch):
                    planned.append(outcome)
                    used.add(robot_id)
                    self._chair_placed(ride.pickup, robot_id)
                    break
                stander = outcome
                if stander is None or stander in seen or stander in used:
                    break
                substitute = by_robot.get(stander)
                if substitute is None or best_robot(need, [substitute], self.energy) is None:
                    break
                log.info("ride %s: robot %s stands on its way; tried for it", ride.id, stander)
                seen.add(stander)
                robot_id = stander
        return planned

    def _dispatch(
        self, ride: Ride, robot_id: str, pose: tuple[float, ...]
    ) -> Dispatch | str | None:
        """``ride``'s dispatch to ``robot_id``; else the idle robot standing on its way
        (it may take the ride itself) or None."""
        try:
            to_pickup = self.floor.route_from_pose(pose[0], pose[1], ride.pickup, mode="any")
            towing = self.floor.route(ride.pickup, ride.destination, mode="towing")
            if (
                why := self._in_the_way(robot_id, to_pickup, towing, pickup=ride.pickup)
            ) is not None:
                log.info("ride %s waits: its route passes %s", ride.id, why)
                return self._stander(robot_id, to_pickup, towing)
            if self.traffic is not None and (
                ahead := self.traffic.standing_on(robot_id, to_pickup, segments=True)
            ):
                # on one tape nobody overtakes: the robot standing ahead on the way to the
                # pickup is nearer along it, and would otherwise have to make way past this one
                return ahead
            order = ride_order(
                self.floor.hospital,
                order_id=new_order_id("ride", ride.id),
                to_pickup=to_pickup,
                towing=towing,
                wheelchair_model=ride.wheelchair_model,
            )
        except RouteUnavailable as exc:
            log.warning("ride %s not given to %s: %s", ride.id, robot_id, exc.reason)
            return None
        except Exception:
            log.exception("ride %s not given to %s: planning failed", ride.id, robot_id)
            return None
        urgent = ride.priority == "urgent"
        return Dispatch(ride.id, robot_id, order, ride.wheelchair_model, urgent)

    def _chair_placed(self, pickup: str, robot_id: str) -> None:
        """The ride's chair will stand on its pickup's slot: later rides of this pass are
        not routed through it (two given in one pass, the far one behind the near one's
        chair, waited for each other)."""
        if self.traffic is not None and (slot := self.traffic.slot_of.get(pickup)) is not None:
            self.traffic.table.chairs[slot] = robot_id

    def _stander(self, robot_id: str, *routes: Route) -> str | None:
        if self.traffic is None:
            return None
        for route in routes:
            if (rid := self.traffic.standing_on(robot_id, route)) is not None:
                return rid
        return None

    def _in_the_way(self, robot_id: str, *routes: Route, pickup: str) -> str | None:
        """A station slot on the ride's routes that another robot occupies: stations in a
        row are served in an order that never drives through an occupied one."""
        if self.traffic is None:
            return None
        for route in routes:
            if (why := self.traffic.passes_occupied(robot_id, route, pickup=pickup)) is not None:
                return why
        return None

    def _candidate_or_none(self, robot: Robot, pickups: set[str]) -> RobotCandidate | None:
        """The robot as a candidate; None (logged) if its data breaks the planning.

        One robot's bad report (a pose stored before the link bounded them) must not
        stop the pass for the rest of the fleet.
        """
        try:
            return self._candidate(robot, pickups)
        except Exception:
            log.exception("robot %s left out of this assignment pass", robot.id)
            return None

    def _candidate(self, robot: Robot, pickups: set[str]) -> RobotCandidate:
        pose = self.fleet.pose_of(robot)
        soc = self.fleet.soc_of(robot) or 0.0
        distances = (
            {p: self.floor.distance_from_pose_m(pose[0], pose[1], p) for p in pickups}
            if pose is not None
            else {p: math.inf for p in pickups}
        )
        return RobotCandidate(robot.id, soc, distances)

    async def _commit(self, planned: list[Dispatch]) -> list[Dispatch]:
        """Attach the planned pairs that are still free (the rides index backs this up)."""
        done = []
        async with unit_of_work(self.db, self.bus) as unit:
            lock = unit.locks_rows
            for d in planned:
                robot = await unit.session.get(Robot, d.robot_id, with_for_update=lock)
                ride = await unit.session.get(Ride, d.ride_id, with_for_update=lock)
                if robot is None or ride is None:
                    continue
                if robot.status != RobotStatus.IDLE.value or robot.ride_id is not None:
                    continue
                if ride.status != RideStatus.QUEUED.value:
                    continue
                attach_ride(unit, self.fleet, ride, robot, actor=DISPATCHER_ACTOR)
                set_order(ride, d.order)
                self.fleet.live_of(robot.id).docked_model = d.wheelchair_model
                done.append(d)
        return done

    async def _requeue(self, dispatch: Dispatch, reason: str) -> None:
        async with unit_of_work(self.db, self.bus) as unit:
            ride = await unit.session.get(Ride, dispatch.ride_id, with_for_update=unit.locks_rows)
            robot = await unit.session.get(
                Robot, dispatch.robot_id, with_for_update=unit.locks_rows
            )
            if ride is None or ride.order_id != dispatch.order.order_id:
                return
            await abort_ride(unit, self.fleet, ride, robot, actor=DISPATCHER_ACTOR, reason=reason)
