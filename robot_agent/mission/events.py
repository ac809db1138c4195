"""What the executor reports: events for the agent link, and a status snapshot for state."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

from protocol.agent_link import EventKind, ObstacleKind, RobotMode
from protocol.geometry import Pose2D

ErrorLevel = Literal["warning", "fatal"]


@dataclass(frozen=True, slots=True)
class MissionEvent:
    """A fact the dispatcher must not miss (sent as a numbered, acknowledged link event)."""

    kind: EventKind
    order_id: str | None
    t_s: float
    node_id: str | None = None
    station: str | None = None
    reason: str | None = None
    pose: Pose2D | None = None
    tag_id: int | None = None  # arrived: the floor tag that confirmed the node, None: none seen
    obstacle: ObstacleKind | None = None  # the protective field's events: what is in the way
    blocked_for_s: float | None = None  # blocked, unblocked: how long the robot has waited
    obstacle_at: tuple[float, float] | None = None  # [m] in G: where the field saw it


@dataclass(frozen=True, slots=True)
class MissionError:
    """A condition shown in every state message until it clears."""

    code: str
    level: ErrorLevel
    message: str


@dataclass(frozen=True, slots=True)
class ExecutorStatus:
    """The executor's view of itself, for the 5 Hz state message and for logs."""

    pose: Pose2D
    mode: RobotMode
    phase: str  # the ride phase for trajectories: to_pickup, docking, towing, ...
    speed_mps: float
    cross_track_m: float
    paused: bool
    estopped: bool
    driving: bool
    errors: tuple[MissionError, ...] = field(default_factory=tuple)
