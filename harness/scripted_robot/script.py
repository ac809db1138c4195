"""What the scripted fake robot does and how fast: one ``Script`` per robot.

Two paces. Node by node (``step_s`` set, the default): every edge, dock, undock
and charge step takes ``step_s`` of wall clock and the robot jumps from node to
node; quick and repeatable, for the dispatcher's tests. Walking (``step_s=None``,
the command): each edge's lane points at ``speed_mps`` (``towing_speed_mps`` with
a patient on board), docks taking ``dock_s``, all in simulated time running
``time_scale`` times the wall clock, so a person can watch it on a dashboard.

The trouble fields make one thing go wrong, as a real robot would report it: a
failed dock, a lost lane, a stop short of a node until the test lets it go on.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Literal

ScriptName = Literal["rides", "dock-fail", "lane-lost"]


@dataclass
class Script:
    """How fast the robot goes and what trouble it is told to have.

    Not frozen on purpose: a test changes it while the robot runs (a hold moved to
    a later node, a charger that stops charging), and the robot reads it afresh at
    every step, as a person would flip a switch on a bench robot.
    """

    # -- pace
    step_s: float | None = 0.03  # [s] wall clock per node step; None: walk the lanes at speed
    speed_mps: float = 0.6  # [m/s] walking, driving alone
    towing_speed_mps: float = 0.5  # [m/s] walking, with a patient on board
    time_scale: float = 1.0  # walking: simulated seconds per wall-clock second
    tick_s: float = 0.05  # [s] walking: wall-clock step of the walk
    dock_s: float = 4.0  # [s] walking: ramp, stopper, expander (simulated time)
    undock_s: float = 3.0  # [s] walking: retract, drive off (simulated time)
    drain_soc_per_m: float = 0.0008  # state of charge used per metre driven
    charge_soc_per_s: float = 0.002  # walking: state of charge gained per simulated second
    charge_per_step: float = 0.2  # node by node: state of charge gained per step
    # -- trouble
    dock_fails: str | None = None  # every dock fails with this dock_failed reason
    lane_lost_at: int | Literal["towing"] | None = None  # the lane is lost on the edge into
    # this node index; "towing": on the order's first towing edge
    lane_lost_after: float = 1.0  # fraction of that edge driven when it is lost (1: at the node)
    lane_lost_reason: str | None = None  # None: worded as the agent words it
    hold_at: int | None = None  # stop short of this node index until ``ScriptedRobot.release()``
    arrival_tags: dict[str, int] = field(default_factory=dict)  # station -> tag seen there


def named_script(name: ScriptName, *, time_scale: float = 1.0) -> Script:
    """The command's ``--script``: walking the lanes, with one kind of trouble or none."""
    script = Script(step_s=None, time_scale=time_scale)
    if name == "dock-fail":
        script.dock_fails = "casters missed the ramp: chair 7 cm left of centre"
    elif name == "lane-lost":
        script.lane_lost_at, script.lane_lost_after = "towing", 0.5
    return script
