"""Convoys into a row of pickups: who reaches a slot before it reaches the tape beyond.

Pickups in a row on one dead-end tape were served one robot at a time: a robot
docked deep in the row drives out through every slot nearer the way out, so the
robot sent to one of those would meet it head-on, and the assigner kept its ride
queued. Yet a robot sent to a pickup *nearer the way out* than where the other
robot already is never meets it: it drives in behind the other (which is past
that slot already), docks, and leaves ahead of it, while the other cannot come out
past the chair waiting in that slot, nor past the robot docking there (a slot holds
one robot). So the other's way out through the newcomer's stretch is no conflict
as long as that way first passes the newcomer's slot: ``reaches_first``.
"""

from __future__ import annotations

from collections.abc import Collection
from typing import Protocol

from routing.traffic.resources import Step


class Plan(Protocol):
    """What a convoy needs of ``allocation.Plan`` (which imports this module)."""

    edges: list[list[Step]]
    edge: int
    done_m: float


def steps_ahead(plan: Plan) -> list[Step]:
    """The steps of ``plan`` the robot has still to drive, in driving order."""
    out: list[Step] = []
    for k in range(plan.edge, len(plan.edges)):
        out += [st for st in plan.edges[k] if k > plan.edge or st.exit_m >= plan.done_m]
    return out


def reaches_first(plan: Plan, held: Collection[str], first: str, then: Collection[str]) -> bool:
    """Whether the robot of ``plan`` (holding ``held``) drives into slot ``first`` before
    it drives into any of ``then``, and has not been granted ``first`` yet: it comes to
    ``then`` only past ``first``."""
    if first in held:
        return False
    for step in steps_ahead(plan):
        if step.resource == first:
            return True
        if step.resource in then:
            return False
    return False
