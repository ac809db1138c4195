"""A docking that waits for staff: the robot's ``dock_blocked`` report and the retry.

When the robot measures the waiting chair out of its reach (or finds none) it
holds at the pickup, sends ``dock_blocked`` with the measured offset, and shows
the same text as a warning (``chair_out_of_reach`` / ``chair_not_found``) in its
states until staff send ``retry_docking`` or its ``dock_help_timeout_s`` ends the
docking with ``dock_failed`` (docs/agent-link.md). Here:

* the report goes into the ride's audit log (a ``docking -> docking`` row naming
  the robot and the offset) and into ``LiveRobot.docking_blocked``, which the
  ride's API view and its ``ride.updated`` events carry as ``docking_blocked``;
* the robot's states keep that field true: it is set while they show the warning
  and cleared once they do not (a dispatcher restarted during the wait still
  knows), except just after a retry, when a state sent before the robot took it
  may still show the old warning;
* ``retry`` checks that the ride's docking waits (409 naming the ride and its
  state otherwise), records who asked in the audit log and sends the action.
"""

from __future__ import annotations

import time

from protocol.agent_link import State
from protocol.states import RideStatus
from server.db.models import Ride, utcnow
from server.domain.errors import Conflict, RobotUnreachable
from server.services.audit import record_transition
from server.services.fleet import Fleet
from server.services.unit_of_work import Unit
from server.services.views import LiveRobot, ride_public

STAFF_CODES = frozenset({"chair_out_of_reach", "chair_not_found"})  # the agent's warnings
RETRY_GRACE_S = 2.0  # [s] after a retry, states still showing the old warning are stale


def blocked_in_state(state: State) -> str | None:
    """The warning a state shows while its docking waits for staff, else None."""
    for entry in state.errors:
        if entry.code in STAFF_CODES:
            return entry.message
    return None


def note_state(live: LiveRobot, state: State, *, now_monotonic: float | None = None) -> bool:
    """Follow the robot's states; True when ``live.docking_blocked`` changed."""
    now = time.monotonic() if now_monotonic is None else now_monotonic
    shown = blocked_in_state(state)
    if shown is not None and now - live.retry_sent_monotonic < RETRY_GRACE_S:
        return False  # sent before the robot took the retry
    if shown == live.docking_blocked:
        return False
    live.docking_blocked = shown
    return True


def record_blocked(
    unit: Unit, fleet: Fleet, ride: Ride, robot_id: str, reason: str | None, *, actor: str
) -> None:
    """A ``dock_blocked`` event of the ride's order: audit row, live field, ride event."""
    reason = reason or "the chair is out of the robot's reach"
    fleet.live_of(robot_id).docking_blocked = reason
    _record_docking_note(
        unit, ride, f"docking waits for staff at {ride.pickup}: {reason}", actor, reason
    )


def _record_docking_note(
    unit: Unit, ride: Ride, note: str, actor: str, docking_blocked: str | None
) -> None:
    """An audit row of a docking ride that keeps its status, and the ride's event."""
    record_transition(
        unit.session,
        entity="ride",
        entity_id=ride.id,
        from_status=RideStatus.DOCKING,
        to_status=RideStatus.DOCKING,
        actor=actor,
        reason=note,
    )
    ride.updated_at = utcnow()
    unit.emit(
        "ride.updated",
        str(ride.id),
        lambda: ride_public(ride, docking_blocked=docking_blocked).model_dump(mode="json"),
    )


def check_waiting(ride: Ride, fleet: Fleet) -> str:
    """The robot id of a ride whose docking waits for staff; ``Conflict`` naming the ride
    and its state otherwise (or ``RobotUnreachable`` when its link is down)."""
    status = RideStatus(ride.status)
    if status is not RideStatus.DOCKING or ride.robot_id is None:
        raise Conflict(
            f"ride {ride.id} is {status.value}: only a ride whose docking waits for staff "
            "can retry docking"
        )
    live = fleet.live.get(ride.robot_id)
    if live is None or live.docking_blocked is None:
        raise Conflict(
            f"ride {ride.id} is docking and robot {ride.robot_id} has not reported its chair "
            "out of reach: there is nothing to retry"
        )
    if not fleet.connected(ride.robot_id):
        raise RobotUnreachable(ride.robot_id)
    return ride.robot_id


def record_retry(unit: Unit, fleet: Fleet, ride: Ride, robot_id: str, *, actor: str) -> None:
    """Audit row for the retry; the field clears until the robot reports again."""
    live = fleet.live_of(robot_id)
    live.docking_blocked = None
    live.retry_sent_monotonic = time.monotonic()
    note = f"retry docking at {ride.pickup}: staff moved the chair (robot {robot_id})"
    _record_docking_note(unit, ride, note, actor, None)
