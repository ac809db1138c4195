"""The docking sequence's phases, attempts and result (values other modules read)."""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Literal

from protocol.robot import WheelchairModel
from robot_agent.mission.dock_estimates import GripEstimate

AttemptOutcome = Literal[
    "engaged", "casters_missed", "asymmetric_load", "off_centre", "end_of_travel_without_load"
]


class DockPhase(enum.Enum):
    LOOK = "look"  # face the chair
    MEASURE = "measure"  # fit it to the depth frames
    BLOCKED = "blocked"  # out of reach: waiting for staff
    ALIGN = "align"
    REVERSE = "reverse"
    SETTLE = "settle"
    EXPAND = "expand"
    VERIFY = "verify"
    RETRACT = "retract"
    DOCKED = "docked"
    FAILED = "failed"


@dataclass(frozen=True, slots=True)
class DockAttempt:
    """One try: where the robot aimed (station frame) and what the sensors said."""

    index: int
    lateral_offset_m: float
    yaw_offset_rad: float
    outcome: AttemptOutcome
    left_load_n: float
    right_load_n: float
    reason: str


@dataclass(frozen=True, slots=True)
class DockResult:
    success: bool
    attempts: tuple[DockAttempt, ...]
    reason: str  # what happened, for the docked / dock_failed event
    model: WheelchairModel | None  # the chair on the pads (catalog), None on failure
    grip: GripEstimate | None
