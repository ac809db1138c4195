"""How agent reports move a ride along its lifecycle. Applying a report twice is harmless.

Reports can arrive late or twice (replayed events, a state sent before an event),
so a ride only ever moves forward along

    assigned -> to_pickup -> docking -> towing -> undocking -> completed

stepping through (and auditing) every state in between; a report for an earlier
phase is ignored. A stalled ride resumes at the phase the agent reports.
"""

from __future__ import annotations

from sqlalchemy import select

from protocol.states import RideStatus, RobotStatus
from server.db.models import AuditEntry, Ride, Robot, utcnow
from server.services.audit import DISPATCHER_ACTOR
from server.services.fleet import Fleet
from server.services.transitions import detach_ride, move_ride, move_robot
from server.services.unit_of_work import Unit

R = RideStatus
FORWARD: tuple[RideStatus, ...] = (
    R.ASSIGNED,
    R.TO_PICKUP,
    R.DOCKING,
    R.TOWING,
    R.UNDOCKING,
    R.COMPLETED,
)
_RANK = {status: i for i, status in enumerate(FORWARD)}
KEEP_WHEN_SILENT = frozenset({RobotStatus.OFFLINE, RobotStatus.OUT_OF_SERVICE, RobotStatus.FAULT})


def phase_needed(kind: str, arrival: RideStatus | None) -> RideStatus | None:
    """The phase a ride must have reached before an event of ``kind`` may move it on.

    ``docked`` needs ``docking`` (the robot arrived at the pickup); ``completed``, and an
    arrival at the destination (``arrival`` is ``undocking``), need ``towing`` (the chair
    docked). None: the event may come at any phase.
    """
    if kind == "docked":
        return R.DOCKING
    if kind == "completed" or (kind == "arrived" and arrival is R.UNDOCKING):
        return R.TOWING
    return None


def reached(phase: RideStatus, needed: RideStatus) -> bool:
    """``phase`` is ``needed`` or later along ``FORWARD``."""
    return phase in _RANK and _RANK[phase] >= _RANK[needed]


async def status_before_stall(unit: Unit, ride: Ride) -> RideStatus:
    """The phase a stalled ride was in when its robot went silent."""
    row = await unit.session.scalar(
        select(AuditEntry.from_status)
        .where(
            AuditEntry.entity == "ride",
            AuditEntry.entity_id == str(ride.id),
            AuditEntry.to_status == R.STALLED.value,
        )
        .order_by(AuditEntry.id.desc())
        .limit(1)
    )
    return RideStatus(row) if row else R.ASSIGNED


async def effective_phase(unit: Unit, ride: Ride) -> RideStatus:
    status = RideStatus(ride.status)
    return await status_before_stall(unit, ride) if status is R.STALLED else status


async def advance(unit: Unit, ride: Ride, target: RideStatus, *, actor: str, reason: str) -> bool:
    """Move ``ride`` forward to ``target`` through every phase between; False if stale.

    A stalled ride resumes at ``target`` but never before the phase it stalled in: a
    hello's progress cannot tell docking from towing at the pickup node, the audit can.
    """
    current = RideStatus(ride.status)
    if target not in _RANK or current.is_terminal:
        return False
    if current is R.STALLED:
        before = await status_before_stall(unit, ride)
        if before in _RANK and _RANK[before] > _RANK[target]:
            target = before
        move_ride(unit, ride, target, actor=actor, reason=f"resumed: {reason}")
        return True
    if current not in _RANK or _RANK[target] <= _RANK[current]:
        return False
    for step in FORWARD[_RANK[current] + 1 : _RANK[target] + 1]:
        move_ride(unit, ride, step, actor=actor, reason=reason)
    return True


async def finish_ride(
    unit: Unit, fleet: Fleet, ride: Ride, robot: Robot | None, *, actor: str
) -> None:
    """The agent completed the ride's order: completed, robot free again."""
    done = await advance(unit, ride, R.COMPLETED, actor=actor, reason="order completed")
    if done and robot is not None and robot.ride_id == ride.id:
        detach_ride(unit, fleet, robot, actor=actor, reason=f"ride {ride.id} completed")


async def abort_ride(
    unit: Unit, fleet: Fleet, ride: Ride, robot: Robot | None, *, actor: str, reason: str
) -> RideStatus:
    """The robot cannot go on: re-queue the ride before pickup, fail it once towing.

    Returns the ride's new status. The robot is released from the ride either way.
    """
    if RideStatus(ride.status).is_terminal:
        return RideStatus(ride.status)
    phase = await effective_phase(unit, ride)
    target = R.FAILED if phase.patient_on_board else R.QUEUED
    why = reason if target is R.FAILED else f"re-queued: {reason}"
    move_ride(unit, ride, target, actor=actor, reason=why)
    if robot is not None and robot.ride_id == ride.id:
        detach_ride(unit, fleet, robot, actor=actor, reason=f"ride {ride.id}: {reason}")
    return target


def fail_ride(
    unit: Unit, fleet: Fleet, ride: Ride, robot: Robot | None, *, actor: str, reason: str
) -> None:
    if RideStatus(ride.status).is_terminal:
        return
    move_ride(unit, ride, R.FAILED, actor=actor, reason=reason)
    if robot is not None and robot.ride_id == ride.id:
        detach_ride(unit, fleet, robot, actor=actor, reason=f"ride {ride.id} failed")


def stall(
    unit: Unit, fleet: Fleet, robot: Robot, ride: Ride | None, *, actor: str, reason: str
) -> None:
    """The robot went silent: offline, its ride stalled.

    A robot out of service or in fault keeps that status (with ``connected`` false):
    it must not come back as idle just because its agent reconnects.
    """
    if RobotStatus(robot.status) not in KEEP_WHEN_SILENT:
        move_robot(unit, fleet, robot, RobotStatus.OFFLINE, actor=actor, reason=reason)
    if ride is not None and RideStatus(ride.status).holds_robot and ride.status != R.STALLED:
        move_ride(unit, ride, R.STALLED, actor=actor, reason=reason)


async def resolve_stall(
    unit: Unit,
    fleet: Fleet,
    ride: Ride,
    robot: Robot | None,
    *,
    requeue_after_s: float,
    fail_after_s: float,
) -> RideStatus | None:
    """A ride stalled long enough: re-queued before pickup, failed once a patient is on board.

    The failure names the robot and where it was last seen, so staff can go to the
    patient. Returns the new status, or None while the ride may still wait.
    """
    stalled_s = (utcnow() - ride.updated_at).total_seconds()
    before = await status_before_stall(unit, ride)
    robot_id = ride.robot_id or "?"
    if not before.patient_on_board:
        if stalled_s < requeue_after_s:
            return None
        reason = f"robot {robot_id} silent for {stalled_s:.0f} s"
        return await abort_ride(unit, fleet, ride, robot, actor=DISPATCHER_ACTOR, reason=reason)
    if stalled_s < fail_after_s:
        return None
    where = ""
    pose = fleet.pose_of(robot) if robot is not None else None
    if pose is not None:
        where = f", last seen at ({pose[0]:.1f}, {pose[1]:.1f})"
    reason = (
        f"robot {robot_id} silent for {stalled_s:.0f} s while {before.value} with a patient"
        f"{where}; staff must attend the patient"
    )
    fail_ride(unit, fleet, ride, robot, actor=DISPATCHER_ACTOR, reason=reason)
    return RideStatus.FAILED
