"""Ride and robot states shared by the dispatcher, the agents and the dashboard.

The allowed transitions between these states live in ``server.domain.lifecycle``;
this module only names the states so that every process spells them the same way.
"""

from __future__ import annotations

from enum import StrEnum
from typing import Literal

RidePriority = Literal["normal", "urgent"]


class RideStatus(StrEnum):
    """Where a ride is in its life.

    queued -> assigned -> to_pickup -> docking -> towing -> undocking -> completed,
    or cancelled, or failed (with a reason). ``stalled`` means the robot went silent
    mid-ride; the ride resumes from the progress the agent reports on reconnect.
    """

    QUEUED = "queued"
    ASSIGNED = "assigned"
    TO_PICKUP = "to_pickup"
    DOCKING = "docking"
    TOWING = "towing"
    UNDOCKING = "undocking"
    COMPLETED = "completed"
    CANCELLED = "cancelled"
    FAILED = "failed"
    STALLED = "stalled"

    @property
    def is_terminal(self) -> bool:
        return self in _TERMINAL_RIDE

    @property
    def holds_robot(self) -> bool:
        """True while a robot is committed to the ride (never two such rides per robot)."""
        return self in ACTIVE_RIDE_STATUSES

    @property
    def patient_on_board(self) -> bool:
        """True once the wheelchair is coupled: the ride can no longer be re-queued."""
        return self in (RideStatus.TOWING, RideStatus.UNDOCKING)


_TERMINAL_RIDE = frozenset({RideStatus.COMPLETED, RideStatus.CANCELLED, RideStatus.FAILED})

ACTIVE_RIDE_STATUSES: tuple[RideStatus, ...] = (
    RideStatus.ASSIGNED,
    RideStatus.TO_PICKUP,
    RideStatus.DOCKING,
    RideStatus.TOWING,
    RideStatus.UNDOCKING,
    RideStatus.STALLED,
)


class RobotStatus(StrEnum):
    """What a robot is doing, as the dispatcher sees it."""

    OFFLINE = "offline"
    IDLE = "idle"
    BUSY = "busy"
    CHARGING = "charging"
    PAUSED = "paused"
    ESTOPPED = "estopped"
    FAULT = "fault"
    OUT_OF_SERVICE = "out_of_service"
