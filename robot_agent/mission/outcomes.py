"""How a mission step ended, for the executor to turn into states, events and errors.

A step returns None on every tick it goes on and one of these on the tick it
ends. It never changes the executor itself, so the state machine, the event
queue and the chair on board have one owner; what the executor does with each:

    Arrived      a run reached its end node    ``arrived`` at a station; the node's actions
    ActionDone   a node action is over         the node's next action
    Docked       the chair is on the pads      the chair on board, ``docked``; next action
    Undocked     the robot is off the casters  no chair on board, ``undocked``; next action
    Failed       the step cannot go on         state FAILED, the event ``kind`` with the reason
    NeedsStaff   the step waits for people     ``dock_blocked`` and a state warning; it goes on

``NeedsStaff`` is the one outcome that does not end its step: the docking holds
(wheels stopped) until a ``retry_docking`` instant action or its time limit.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from robot_agent.mission.dock_types import DockResult

FailureKind = Literal["lane_lost", "dock_failed", "coupling_fault", "order_failed"]


@dataclass(frozen=True, slots=True)
class Arrived:
    """The run reached order node ``node_index``; ``tag_id``: the floor tag that confirmed
    it (None: reached on dead reckoning, or a safe-point stop short of any node)."""

    node_index: int
    tag_id: int | None


@dataclass(frozen=True, slots=True)
class ActionDone:
    """The current node action is over: on to the node's next one."""


@dataclass(frozen=True, slots=True)
class Docked:
    """The docking engaged: ``result.model`` is on the pads, a patient on board."""

    result: DockResult


@dataclass(frozen=True, slots=True)
class Undocked:
    """The pads let go of the casters and the robot drove clear of the chair."""


@dataclass(frozen=True, slots=True)
class Failed:
    """The step cannot go on. ``kind``: the event sent; ``fatal_code``: the state error
    shown until the next order, if any; ``dock``: a failed docking's record, for reports."""

    kind: FailureKind
    reason: str
    fatal_code: str | None = None
    dock: DockResult | None = None


@dataclass(frozen=True, slots=True)
class NeedsStaff:
    """The step holds until staff act: ``code`` names the state warning shown meanwhile
    (``chair_out_of_reach``, ``chair_not_found``), ``reason`` says what to do."""

    code: str
    reason: str


Outcome = Arrived | ActionDone | Docked | Undocked | Failed | NeedsStaff
