"""The executor's states and the table of allowed transitions (anything else raises)."""

from __future__ import annotations

import enum


class MissionState(enum.Enum):
    IDLE = "idle"
    DRIVING = "driving"
    DOCKING = "docking"
    UNDOCKING = "undocking"
    CHARGING = "charging"
    WAITING = "waiting"  # a timed stop action, or at the base's end for the next release
    HOLDING = "holding"  # cancelled with a patient on board: waiting for staff
    FINISHED = "finished"
    FAILED = "failed"
    CANCELLED = "cancelled"


S = MissionState
ACTIVE = {S.DRIVING, S.DOCKING, S.UNDOCKING, S.CHARGING, S.WAITING}
DONE = {S.IDLE, S.FINISHED, S.FAILED, S.CANCELLED, S.HOLDING}
TRANSITIONS: dict[MissionState, frozenset[MissionState]] = {
    **{s: frozenset(ACTIVE | {S.FINISHED}) for s in DONE},
    S.DRIVING: frozenset(ACTIVE | {S.FINISHED, S.FAILED, S.CANCELLED, S.HOLDING}),
    S.DOCKING: frozenset(
        {S.DRIVING, S.FINISHED, S.FAILED, S.CANCELLED, S.HOLDING, S.UNDOCKING, S.WAITING}
    ),
    S.UNDOCKING: frozenset(
        {S.DRIVING, S.FINISHED, S.FAILED, S.CANCELLED, S.HOLDING, S.CHARGING, S.WAITING}
    ),
    S.CHARGING: frozenset({S.FINISHED, S.CANCELLED, S.FAILED, S.DRIVING}),
    S.WAITING: frozenset(ACTIVE | {S.FINISHED, S.CANCELLED, S.HOLDING, S.FAILED}),
}
ORDER_STATUS = {S.FINISHED: "finished", S.FAILED: "failed", S.CANCELLED: "cancelled"}


class IllegalTransition(RuntimeError):
    """The executor tried a state change the table forbids (a bug, never a user error)."""


def check_transition(current: MissionState, new: MissionState) -> None:
    if new is not current and new not in TRANSITIONS[current]:
        raise IllegalTransition(f"mission state {current.value} -> {new.value} is not allowed")
