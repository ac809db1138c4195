"""Robots: registration, reads, and the operator commands (pause, e-stop, charge ...).

A command that needs the robot (pause, resume, e-stop, release, charge) is sent
over the agent link first and only then recorded, so a 409 "not connected" never
leaves the database claiming a state the robot does not know about.
"""

from __future__ import annotations

import math
import time
from typing import TYPE_CHECKING, Literal

from sqlalchemy import select
from sqlalchemy.exc import IntegrityError

from protocol.agent_link import InstantActionType
from protocol.states import RobotStatus
from routing import Route
from server.db.models import Robot, utcnow
from server.db.session import Database
from server.domain.errors import Conflict, NotFound, RobotUnreachable
from server.domain.lifecycle import check_robot
from server.schemas import RobotCreate, RobotPublic
from server.services.audit import record_transition
from server.services.charging import nearest_free_charger
from server.services.commanded import Commanded
from server.services.dispatch_link import OrderSender
from server.services.event_bus import EventBus
from server.services.fleet import Fleet
from server.services.floor_plan import FloorPlan
from server.services.order_tracking import charge_order, instant_action, new_order_id
from server.services.transitions import emit_robot, move_robot
from server.services.unit_of_work import Unit, unit_of_work

if TYPE_CHECKING:
    from server.services.traffic import TrafficService

Command = Literal["pause", "resume", "estop", "release", "charge", "out-of-service", "in-service"]
B = RobotStatus

# command -> (instant action sent first, or None)
_ACTIONS: dict[str, InstantActionType | None] = {
    "pause": "pause",
    "resume": "resume",
    "estop": "estop",
    "release": "release_estop",
    "charge": None,
    "out-of-service": None,
    "in-service": None,
}


class RobotService:
    def __init__(
        self,
        *,
        db: Database,
        bus: EventBus,
        floor: FloorPlan,
        fleet: Fleet,
        sender: OrderSender,
        command_ack_timeout_s: float = 3.0,
    ) -> None:
        self.command_ack_timeout_s = command_ack_timeout_s  # server.services.commanded
        self.traffic: TrafficService | None = None
        self.db = db
        self.bus = bus
        self.floor = floor
        self.fleet = fleet
        self.sender = sender

    async def register(self, body: RobotCreate, *, actor: str) -> tuple[RobotPublic, bool]:
        """Add a robot (offline until its agent connects); an existing id is renamed."""
        try:
            return await self._register(body, actor=actor)
        except IntegrityError:
            # Its agent connected (and registered it) at the same moment: rename that row.
            return await self._register(body, actor=actor)

    async def _register(self, body: RobotCreate, *, actor: str) -> tuple[RobotPublic, bool]:
        async with unit_of_work(self.db, self.bus) as unit:
            robot = await unit.session.get(Robot, body.id)
            created = robot is None
            if robot is None:
                robot = await ensure_robot(unit, body.id, name=body.name, actor=actor)
            else:
                robot.name = body.name
                robot.updated_at = utcnow()
            emit_robot(unit, self.fleet, robot)
        return self.fleet.view(robot), created

    async def list(self) -> list[RobotPublic]:
        async with self.db.read() as session:
            robots = (await session.scalars(select(Robot).order_by(Robot.id))).all()
        return [self.fleet.view(r) for r in robots]

    async def read(self, robot_id: str) -> RobotPublic | None:
        async with self.db.read() as session:
            robot = await session.get(Robot, robot_id)
        return None if robot is None else self.fleet.view(robot)

    async def command(self, robot_id: str, command: Command, *, actor: str) -> RobotPublic:
        """Apply an operator command; ``IllegalTransition`` / ``RobotUnreachable`` -> 409."""
        async with self.db.read() as session:
            robot = await session.get(Robot, robot_id)
        if robot is None:
            raise NotFound("robot", robot_id)
        if command == "charge":
            return await self.send_to_charge(robot_id, actor=actor)
        target = self._target(robot, command)
        check_robot(robot.id, RobotStatus(robot.status), target)
        action = _ACTIONS[command]
        if action is not None:
            await self._send_action(robot, action, reason=f"{command} by {actor}")
        async with unit_of_work(self.db, self.bus) as unit:
            robot = await lock_robot(unit, robot_id)
            had_charger = robot.charger is not None
            # The agent's next state may have recorded the change already ("paused on the
            # robot"); then there is nothing left to do (move_robot is a no-op at target).
            move_robot(unit, self.fleet, robot, target, actor=actor, reason=f"{command} by {actor}")
        if command == "out-of-service" and had_charger:
            await self._cancel_charging(robot_id)
        return self.fleet.view(robot)

    def _target(self, robot: Robot, command: str) -> RobotStatus:
        status = RobotStatus(robot.status)
        if command == "pause":
            return B.PAUSED
        if command == "estop":
            return B.ESTOPPED
        if command == "release":
            return B.PAUSED if status is B.ESTOPPED else _not_estopped(robot)
        if command == "resume":
            if status is not B.PAUSED:
                raise Conflict(f"robot {robot.id} is {status.value}, not paused; nothing to resume")
            return resumed_status(robot)
        if command == "out-of-service":
            _holds_no_ride(robot)
            return B.OUT_OF_SERVICE
        # in-service
        if status not in (B.OUT_OF_SERVICE, B.FAULT):
            raise Conflict(
                f"robot {robot.id} is {status.value}; only out_of_service or fault "
                "robots can be put back in service"
            )
        _holds_no_ride(robot)  # idle means free for the next ride: never with one attached
        return B.IDLE if self.fleet.connected(robot.id) else B.OFFLINE

    async def _send_action(self, robot: Robot, action: InstantActionType, *, reason: str) -> None:
        # Set before sending: states the agent sent before it took the action must not
        # undo it (server.services.commanded), whether they arrive before or after our write.
        live = self.fleet.live_of(robot.id)
        earlier, now = live.commanded, time.monotonic()
        expected = Commanded.of(action, now_monotonic=now, timeout_s=self.command_ack_timeout_s)
        live.commanded = earlier if expected is None else expected.after(earlier, now_monotonic=now)
        if not await self.sender.action(robot.id, instant_action(action, reason=reason[:500])):
            live.commanded = earlier
            raise RobotUnreachable(robot.id)

    async def _cancel_charging(self, robot_id: str) -> None:
        # Best effort: an agent that is offline now cancels the stray order on reconnect.
        await self.sender.action(robot_id, instant_action("cancel", reason="out of service"))

    async def send_to_charge(self, robot_id: str, *, actor: str) -> RobotPublic:
        """Send an idle robot to its nearest free charger (``Conflict`` if there is none)."""
        async with self.db.read() as session:
            robot = await session.get(Robot, robot_id)
            taken = {c for c in (await session.scalars(select(Robot.charger))).all() if c}
        if robot is None:
            raise NotFound("robot", robot_id)
        check_robot(robot.id, RobotStatus(robot.status), B.CHARGING)
        pose = self.fleet.pose_of(robot)
        if pose is None or not self.fleet.connected(robot.id):
            raise RobotUnreachable(robot.id)
        distances = {
            c: self.floor.distance_from_pose_m(pose[0], pose[1], c) for c in self.floor.chargers
        }
        charger, route = self._charger_route(robot.id, pose, distances, taken)
        order = charge_order(
            self.floor.hospital, order_id=new_order_id("charge", robot.id), route=route
        )
        self.fleet.live_of(robot.id).charge_order_id = order.order_id
        if not await self.sender.order(robot.id, order):
            raise RobotUnreachable(robot.id)
        async with unit_of_work(self.db, self.bus) as unit:
            robot = await lock_robot(unit, robot_id)
            move_robot(unit, self.fleet, robot, B.CHARGING, actor=actor, reason=f"to {charger}")
            robot.charger = charger
        return self.fleet.view(robot)

    def _charger_route(
        self,
        robot_id: str,
        pose: tuple[float, float, float],
        distances: dict[str, float],
        taken: set[str],
    ) -> tuple[str, Route]:
        """The charger to go to and the route there (``Conflict`` if none is free).

        With traffic management on, chargers in a row on one tape fill deepest first,
        and none is chosen whose route drives through a slot another robot occupies."""
        traffic = self.traffic
        if traffic is None:
            charger = nearest_free_charger(distances, taken)
            if charger is None:
                raise Conflict(f"robot {robot_id}: no free charger is reachable")
            return charger, self.floor.route_from_pose(pose[0], pose[1], charger, mode="any")
        options: list[tuple[int, float, str, Route]] = []
        for charger, distance in distances.items():
            if charger in taken or not math.isfinite(distance):
                continue
            route = self.floor.route_from_pose(pose[0], pose[1], charger, mode="any")
            if traffic.passes_occupied(robot_id, route) is None:
                options.append((-traffic.slots_passed(route), distance, charger, route))
        if not options:
            raise Conflict(
                f"robot {robot_id}: no free charger is reachable past the robots in the way"
            )
        # the nearest free charger's row (its tape) fills deepest first; other rows wait
        nearest_lane = self.floor.hospital.station(min(options, key=lambda o: o[1])[2]).lane
        row = [o for o in options if self.floor.hospital.station(o[2]).lane == nearest_lane]
        _, _, charger, route = min(row, key=lambda o: o[:3])
        return charger, route


def resumed_status(robot: Robot) -> RobotStatus:
    """Where a paused robot goes back to: its ride, its charger, or idle."""
    if robot.ride_id is not None:
        return B.BUSY
    if robot.charger is not None:
        return B.CHARGING
    return B.IDLE


def _holds_no_ride(robot: Robot) -> None:
    if robot.ride_id is not None:
        raise Conflict(f"robot {robot.id} holds ride {robot.ride_id}; cancel or finish it first")


def _not_estopped(robot: Robot) -> RobotStatus:
    raise Conflict(f"robot {robot.id} is {robot.status}, not e-stopped; nothing to release")


async def lock_robot(unit: Unit, robot_id: str) -> Robot:
    robot = await unit.session.get(Robot, robot_id, with_for_update=unit.locks_rows)
    if robot is None:
        raise NotFound("robot", robot_id)
    return robot


async def ensure_robot(unit: Unit, robot_id: str, *, name: str | None, actor: str) -> Robot:
    """The robot row, created offline (and audited) the first time the id is seen."""
    robot = await unit.session.get(Robot, robot_id)
    if robot is not None:
        return robot
    now = utcnow()
    robot = Robot(id=robot_id, name=name or robot_id, status=B.OFFLINE.value)
    robot.created_at = now
    robot.updated_at = now
    unit.session.add(robot)
    record_transition(
        unit.session,
        entity="robot",
        entity_id=robot_id,
        from_status=None,
        to_status=B.OFFLINE,
        actor=actor,
        reason="registered",
    )
    await unit.session.flush()
    return robot
