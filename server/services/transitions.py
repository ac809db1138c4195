"""The only places a ride's or robot's status changes: table check, audit row, event."""

from __future__ import annotations

from protocol.states import RideStatus, RobotStatus
from server.db.models import Ride, Robot, utcnow
from server.domain.lifecycle import check_ride, check_robot
from server.services.audit import record_transition
from server.services.fleet import Fleet
from server.services.unit_of_work import Unit
from server.services.views import ride_public

# Pausing, e-stopping or losing the link keeps the charger; resuming goes back to it.
_DROPS_CHARGER = frozenset(
    {RobotStatus.IDLE, RobotStatus.BUSY, RobotStatus.FAULT, RobotStatus.OUT_OF_SERVICE}
)


def move_ride(
    unit: Unit, ride: Ride, target: RideStatus, *, actor: str, reason: str | None = None
) -> None:
    """``current -> target`` if the ride table allows it, else ``IllegalTransition``."""
    current = RideStatus(ride.status)
    check_ride(ride.id, current, target)
    record_transition(
        unit.session,
        entity="ride",
        entity_id=ride.id,
        from_status=current,
        to_status=target,
        actor=actor,
        reason=reason,
    )
    ride.status = target.value
    ride.updated_at = utcnow()
    if target is RideStatus.FAILED:
        ride.failure_reason = (reason or "failed")[:500]
    if target is RideStatus.QUEUED:
        ride.robot_id = None
        ride.order_id = None
        ride.dock_node_index = ride.undock_node_index = None
        ride.dock_node_id = ride.undock_node_id = None
    unit.emit("ride.updated", str(ride.id), lambda: ride_public(ride).model_dump(mode="json"))


def move_robot(
    unit: Unit,
    fleet: Fleet,
    robot: Robot,
    target: RobotStatus,
    *,
    actor: str,
    reason: str | None = None,
) -> None:
    """``current -> target`` if the robot table allows it; a no-op when already there."""
    current = RobotStatus(robot.status)
    if current is target:
        return
    check_robot(robot.id, current, target)
    record_transition(
        unit.session,
        entity="robot",
        entity_id=robot.id,
        from_status=current,
        to_status=target,
        actor=actor,
        reason=reason,
    )
    robot.status = target.value
    robot.status_reason = None if reason is None else reason[:500]
    robot.updated_at = utcnow()
    if target in _DROPS_CHARGER:
        robot.charger = None
    emit_robot(unit, fleet, robot)


def emit_robot(unit: Unit, fleet: Fleet, robot: Robot) -> None:
    unit.emit("robot.updated", robot.id, lambda: fleet.view(robot).model_dump(mode="json"))


def attach_ride(unit: Unit, fleet: Fleet, ride: Ride, robot: Robot, *, actor: str) -> None:
    """Give an idle robot a queued ride (the rides index refuses a second active ride)."""
    move_ride(unit, ride, RideStatus.ASSIGNED, actor=actor, reason=f"robot {robot.id}")
    move_robot(unit, fleet, robot, RobotStatus.BUSY, actor=actor, reason=f"ride {ride.id}")
    ride.robot_id = robot.id
    robot.ride_id = ride.id


def detach_ride(unit: Unit, fleet: Fleet, robot: Robot, *, actor: str, reason: str) -> None:
    """The robot no longer holds a ride; busy becomes idle, other states stay."""
    robot.ride_id = None
    if robot.status == RobotStatus.BUSY:
        move_robot(unit, fleet, robot, RobotStatus.IDLE, actor=actor, reason=reason)
    else:
        emit_robot(unit, fleet, robot)
