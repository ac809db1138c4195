"""Traffic on the lanes: the floor cut into resources a robot must hold before it
enters them (``resources``), and the rules for granting them (``allocation``)."""

from __future__ import annotations

from routing.traffic.allocation import (
    Grant,
    Hold,
    Plan,
    Refusal,
    TrafficTable,
    find_cycle,
    find_cycles,
)
from routing.traffic.resources import (
    EXCLUSIVE_KINDS,
    Piece,
    Resource,
    ResourceKind,
    ResourceMap,
    Step,
    resources_for,
)

__all__ = [
    "EXCLUSIVE_KINDS",
    "Grant",
    "Hold",
    "Piece",
    "Plan",
    "Refusal",
    "Resource",
    "ResourceKind",
    "ResourceMap",
    "Step",
    "TrafficTable",
    "find_cycle",
    "find_cycles",
    "resources_for",
]
