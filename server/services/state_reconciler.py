"""Reconciling the agent's ~5 Hz state with the stored robot and ride.

Flags (e-stop, pause, fatal errors) act on their *changes*: the dispatcher's own
pause is recorded before the agent's next state shows it, and acting on levels
would flip the robot back and forth. Order progress acts on its level: the ride
moves forward to the phase the agent reports (``server.services.progress``).
"""

from __future__ import annotations

import logging
import time
from dataclasses import dataclass, field

from protocol.agent_link import State
from protocol.states import RideStatus, RobotStatus
from server.db.models import Ride, Robot, utcnow
from server.db.session import Database
from server.domain.errors import RouteUnavailable
from server.services.charging import charge_complete
from server.services.commanded import Flags, read_flags
from server.services.dispatch_link import OrderSender
from server.services.event_bus import EventBus
from server.services.fleet import Fleet
from server.services.floor_plan import FloorPlan
from server.services.order_tracking import (
    instant_action,
    marks_of,
    new_order_id,
    ride_phase,
    set_order,
    towing_resume_order,
)
from server.services.progress import abort_ride, advance
from server.services.robots import resumed_status
from server.services.transitions import move_robot
from server.services.unit_of_work import Unit, unit_of_work
from server.services.views import LiveRobot

log = logging.getLogger("towfleet.dispatcher")
B = RobotStatus
PERSIST_INTERVAL_S = 2.0  # [s] live pose/battery written to the robots table at most this often


@dataclass
class StateReconciler:
    db: Database
    bus: EventBus
    fleet: Fleet
    floor: FloorPlan
    sender: OrderSender
    charge_until_soc: float
    _cancelled: dict[str, set[str]] = field(default_factory=dict)

    def forget(self, robot_id: str) -> None:
        """A new link: stray orders may be cancelled again."""
        self._cancelled.pop(robot_id, None)

    async def apply_state(self, robot_id: str, state: State) -> None:
        live = self.fleet.live_of(robot_id)
        reported: Flags = (
            state.estopped,
            state.paused,
            frozenset(e.code for e in state.errors if e.level == "fatal"),
        )
        # A state sent before the agent took an operator's command must not undo it.
        reading = read_flags(live.flags, reported, live.commanded, now_monotonic=time.monotonic())
        live.commanded, flags = reading.pending, reading.flags
        previous, live.flags = reading.previous, flags
        due = time.monotonic() - live.persisted_monotonic >= PERSIST_INTERVAL_S
        signature = self._signature(state, flags, live)
        if signature == live.signature and not due:
            return  # nothing the dispatcher acts on has changed since the last state
        live.signature = signature
        async with self.db.read() as session:
            robot = await session.get(Robot, robot_id)
            ride = await session.get(Ride, robot.ride_id) if robot and robot.ride_id else None
        if robot is None:
            return
        if not (due or previous != flags or self._progress_due(robot, ride, state, live)):
            await self._cancel_stray(robot, ride, state)
            return
        async with unit_of_work(self.db, self.bus) as unit:
            robot = await unit.session.get(Robot, robot_id, with_for_update=unit.locks_rows)
            if robot is None:
                return
            ride = await unit.session.get(Ride, robot.ride_id) if robot.ride_id else None
            self._persist(robot, live)
            # an operator's command sent while this state was on its way here (the robot
            # row may already show it): the state is older than the command, as a stale one
            stale = reading.stale or live.commanded is not reading.pending
            await self._flags(unit, robot, ride, previous, flags, state, stale=stale)
            if ride is not None and RideStatus(ride.status).holds_robot:
                await self._progress(unit, robot, ride, state, live)
        await self._cancel_stray(robot, ride, state)

    def _signature(self, state: State, flags: Flags, live: LiveRobot) -> tuple[object, ...]:
        """What, in a state, can change the stored robot or ride (5 Hz states mostly repeat)."""
        charged = charge_complete(state.battery_soc, charge_until_soc=self.charge_until_soc)
        return (
            state.order_id,
            state.last_node_index,
            state.mode,
            flags,
            charged,
            live.resume_ride_id,
        )

    def _progress_due(self, robot: Robot, ride: Ride | None, state: State, live: LiveRobot) -> bool:
        if robot.status == B.CHARGING and charge_complete(
            state.battery_soc, charge_until_soc=self.charge_until_soc
        ):
            return True
        if ride is None or not RideStatus(ride.status).holds_robot:
            return False
        if live.resume_ride_id == ride.id:
            return True
        if state.order_id != ride.order_id:
            return False
        phase = ride_phase(marks_of(ride), state.last_node_index, mode=state.mode)
        return (phase or RideStatus.TO_PICKUP) != RideStatus(ride.status)

    def _persist(self, robot: Robot, live: LiveRobot) -> None:
        live.persisted_monotonic = time.monotonic()
        if live.pose is not None:
            robot.pose_x_m, robot.pose_y_m, robot.pose_yaw_rad = live.pose
        robot.battery_soc = live.battery_soc
        robot.mode = live.mode
        robot.speed_mps = live.speed_mps
        robot.cross_track_m = live.cross_track_m
        robot.last_seen_at = live.last_seen_at or utcnow()

    async def _flags(
        self,
        unit: Unit,
        robot: Robot,
        ride: Ride | None,
        previous: Flags | None,
        flags: Flags,
        state: State,
        *,
        stale: bool,
    ) -> None:
        actor = f"robot:{robot.id}"
        new_fatal = flags[2] - (previous[2] if previous else frozenset())
        if new_fatal and robot.status not in (B.FAULT, B.OUT_OF_SERVICE):
            why = "; ".join(e.message for e in state.errors if e.code in new_fatal)
            move_robot(unit, self.fleet, robot, B.FAULT, actor=actor, reason=why)
            if ride is not None:
                await abort_ride(unit, self.fleet, ride, robot, actor=actor, reason=why)
            return
        change = None if stale else stop_flag_change(robot, previous, flags)
        if change is not None:
            move_robot(unit, self.fleet, robot, change[0], actor=actor, reason=change[1])
        elif robot.status == B.CHARGING and charge_complete(
            state.battery_soc, charge_until_soc=self.charge_until_soc
        ):
            self._charged(unit, robot, state)

    def _charged(self, unit: Unit, robot: Robot, state: State) -> None:
        """Charged enough: idle again, and the charge order (still running) is ended."""
        reason = f"charged to {state.battery_soc:.0%}"
        move_robot(unit, self.fleet, robot, B.IDLE, actor=f"robot:{robot.id}", reason=reason)
        if state.order_id and state.order_id.startswith("charge-"):
            action = instant_action("cancel", order_id=state.order_id, reason="charged")
            robot_id = robot.id
            unit.later(lambda: self.sender.action(robot_id, action))

    async def _progress(
        self, unit: Unit, robot: Robot, ride: Ride, state: State, live: LiveRobot
    ) -> None:
        actor = f"robot:{robot.id}"
        if live.resume_ride_id == ride.id and state.order_id != ride.order_id:
            live.resume_ride_id = None
            await self._resume_towing(unit, robot, ride, state)
            return
        if state.order_id != ride.order_id:
            return
        phase = ride_phase(marks_of(ride), state.last_node_index, mode=state.mode)
        where = f"node {state.last_node_id}" if state.last_node_id else "the start"
        await advance(
            unit, ride, phase or RideStatus.TO_PICKUP, actor=actor, reason=f"agent at {where}"
        )

    async def _resume_towing(self, unit: Unit, robot: Robot, ride: Ride, state: State) -> None:
        """The agent lost a towing order (it restarted): re-plan from its pose to the end."""
        try:
            pose = state.pose
            route = self.floor.route_from_pose(
                pose.x_m, pose.y_m, ride.destination, mode="towing", yaw_rad=pose.yaw_rad
            )
        except RouteUnavailable as exc:
            await abort_ride(
                unit,
                self.fleet,
                ride,
                robot,
                actor="dispatcher",
                reason=f"cannot resume towing: {exc}",
            )
            return
        order_id = new_order_id("ride", ride.id)
        order = towing_resume_order(self.floor.hospital, order_id=order_id, towing=route)
        set_order(ride, order)
        robot_id = robot.id
        unit.later(lambda: self.sender.order(robot_id, order))

    async def _cancel_stray(self, robot: Robot, ride: Ride | None, state: State) -> None:
        """Cancel, once, an order the agent runs that belongs to no ride, charge or return."""
        order_id = state.order_id
        if order_id is None or (ride is not None and order_id == ride.order_id):
            return
        if robot.charger is not None and order_id.startswith("charge-"):
            return
        if order_id == self.fleet.live_of(robot.id).charge_order_id:
            return  # sent a moment ago: its charger is being stored
        if order_id.startswith("return-"):
            return  # on its way home (server.services.homing); a ride order replaces it
        sent = self._cancelled.setdefault(robot.id, set())
        if order_id in sent:
            return
        sent.add(order_id)
        action = instant_action("cancel", order_id=order_id, reason="no ride holds this order")
        await self.sender.action(robot.id, action)


def stop_flag_change(
    robot: Robot, previous: Flags | None, flags: Flags
) -> tuple[RobotStatus, str] | None:
    """The status an e-stop or pause switched on the robot itself implies (changes only)."""
    estopped, paused, _ = flags
    was_estopped, was_paused, _ = previous or (False, False, frozenset())
    status = RobotStatus(robot.status)
    if estopped and status not in (B.ESTOPPED, B.OFFLINE):
        return B.ESTOPPED, "e-stop on the robot"
    if was_estopped and not estopped and status is B.ESTOPPED:
        return B.PAUSED, "e-stop released on the robot"
    if paused and not was_paused and status in (B.IDLE, B.BUSY, B.CHARGING):
        return B.PAUSED, "paused on the robot"
    if was_paused and not paused and status is B.PAUSED:
        return resumed_status(robot), "resumed on the robot"
    return None
