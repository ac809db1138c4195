"""Ride and robot lifecycles as transition tables: every legal move is listed in one place.

A transition not in a table is refused with ``IllegalTransition``; the services
never assign a status without going through ``check_ride`` / ``check_robot``.
"""

from __future__ import annotations

from collections.abc import Mapping

from protocol.states import RideStatus, RobotStatus
from server.domain.errors import IllegalTransition

R = RideStatus
_BEFORE_PICKUP = (R.ASSIGNED, R.TO_PICKUP, R.DOCKING)

RIDE_TRANSITIONS: Mapping[RideStatus, frozenset[RideStatus]] = {
    R.QUEUED: frozenset({R.ASSIGNED, R.CANCELLED, R.FAILED}),
    # Before the wheelchair is coupled a ride can go back to the queue (robot fault).
    R.ASSIGNED: frozenset({R.TO_PICKUP, R.QUEUED, R.CANCELLED, R.FAILED, R.STALLED}),
    R.TO_PICKUP: frozenset({R.DOCKING, R.QUEUED, R.CANCELLED, R.FAILED, R.STALLED}),
    R.DOCKING: frozenset({R.TOWING, R.QUEUED, R.CANCELLED, R.FAILED, R.STALLED}),
    # A patient is on board: no cancel, no re-queue; only finishing, failing or stalling.
    R.TOWING: frozenset({R.UNDOCKING, R.FAILED, R.STALLED}),
    R.UNDOCKING: frozenset({R.COMPLETED, R.FAILED, R.STALLED}),
    # On reconnect the agent's reported progress decides where the ride resumes.
    R.STALLED: frozenset(
        {*_BEFORE_PICKUP, R.TOWING, R.UNDOCKING, R.COMPLETED, R.QUEUED, R.CANCELLED, R.FAILED}
    ),
    R.COMPLETED: frozenset(),
    R.CANCELLED: frozenset(),
    R.FAILED: frozenset(),
}

_RIDE_WHY: Mapping[tuple[RideStatus, RideStatus], str] = {
    (R.TOWING, R.CANCELLED): "a patient is being towed; pause or e-stop the robot instead",
    (R.UNDOCKING, R.CANCELLED): "the robot is undocking at the destination",
    (R.COMPLETED, R.CANCELLED): "the ride is already completed",
    (R.CANCELLED, R.CANCELLED): "the ride is already cancelled",
    (R.FAILED, R.CANCELLED): "the ride has already failed",
}

B = RobotStatus
_ANY_ONLINE = frozenset({B.IDLE, B.BUSY, B.CHARGING, B.PAUSED, B.ESTOPPED, B.FAULT})

ROBOT_TRANSITIONS: Mapping[RobotStatus, frozenset[RobotStatus]] = {
    B.OFFLINE: _ANY_ONLINE | {B.OUT_OF_SERVICE},
    B.IDLE: frozenset({B.BUSY, B.CHARGING, B.PAUSED, B.ESTOPPED, B.FAULT, B.OFFLINE})
    | {B.OUT_OF_SERVICE},
    B.BUSY: frozenset({B.IDLE, B.PAUSED, B.ESTOPPED, B.FAULT, B.OFFLINE}),
    B.CHARGING: frozenset({B.IDLE, B.PAUSED, B.ESTOPPED, B.FAULT, B.OFFLINE, B.OUT_OF_SERVICE}),
    # Resume returns to busy (holding a ride), charging or idle.
    B.PAUSED: frozenset({B.IDLE, B.BUSY, B.CHARGING, B.ESTOPPED, B.FAULT, B.OFFLINE})
    | {B.OUT_OF_SERVICE},
    # Releasing an e-stop leaves the robot paused: a person resumes it deliberately.
    B.ESTOPPED: frozenset({B.PAUSED, B.FAULT, B.OFFLINE}),
    B.FAULT: frozenset({B.IDLE, B.ESTOPPED, B.OFFLINE, B.OUT_OF_SERVICE}),
    # Back in service: idle when the agent is connected, offline until it is.
    B.OUT_OF_SERVICE: frozenset({B.IDLE, B.OFFLINE, B.ESTOPPED}),
}

_ROBOT_WHY: Mapping[tuple[RobotStatus, RobotStatus], str] = {
    (B.BUSY, B.OUT_OF_SERVICE): "it holds a ride; cancel or finish the ride first",
    (B.BUSY, B.CHARGING): "it holds a ride",
    (B.ESTOPPED, B.IDLE): "release the e-stop first",
    (B.ESTOPPED, B.BUSY): "release the e-stop first",
    (B.OFFLINE, B.OFFLINE): "it is already offline",
}


def ride_can(current: RideStatus, target: RideStatus) -> bool:
    return target in RIDE_TRANSITIONS[current]


def robot_can(current: RobotStatus, target: RobotStatus) -> bool:
    return target in ROBOT_TRANSITIONS[current]


def check_ride(ride_id: object, current: RideStatus, target: RideStatus) -> None:
    """Raise ``IllegalTransition`` unless the ride table allows ``current -> target``."""
    if not ride_can(current, target):
        why = _RIDE_WHY.get((current, target), "")
        raise IllegalTransition("ride", ride_id, current.value, target.value, why)


def check_robot(robot_id: object, current: RobotStatus, target: RobotStatus) -> None:
    """Raise ``IllegalTransition`` unless the robot table allows ``current -> target``."""
    if not robot_can(current, target):
        why = _ROBOT_WHY.get((current, target), "")
        raise IllegalTransition("robot", robot_id, current.value, target.value, why)
