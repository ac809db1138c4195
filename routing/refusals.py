"""Why no towing route exists, in words a porter can act on.

A towing route must leave the pickup the way its chair faces and reach the
destination the way the destination faces, with no U-turn on a tape between
(``routing.towing_search``). When the search finds none, three more searches
tell which of those conditions cannot be met:

- leaving the pickup its way, reaching the destination either way: fails when
  the pickup is at fault (``RouteError.at == "start"``);
- leaving either way, arriving its way: fails when the destination is;
- both fine alone: only their combination fails (a route would have to turn the
  chair around in between).

Where the lane the route would have to use (ahead of the pickup, behind the
destination) ends without meeting another lane, the reason says so.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Collection, Mapping
from dataclasses import dataclass

from routing.errors import RouteError
from routing.graph import MERGE_M, LaneGraph
from routing.headings import Direction, compass

Search = Callable[[Mapping[int, Collection[int]], Mapping[int, Collection[int]]], bool]
BOTH_WAYS = (1, -1)
END_HERE_M = 0.05  # [m] a lane end this close to a station is "at the station"


@dataclass(frozen=True)
class TowingEnd:
    """A station as one end of a towing route: its node and the way its chair faces.

    ``direction`` is the lane direction (+1 with s) matching ``heading_rad``, the
    docking yaw.
    """

    name: str
    node: int
    lane_id: str
    s_m: float
    direction: Direction
    heading_rad: float


def towing_refusal(
    graph: LaneGraph, a: TowingEnd, b: TowingEnd, *, search: Search, connected: bool
) -> RouteError:
    """The reason no towing route leads from ``a`` to ``b`` (module docstring)."""
    if not connected:
        return RouteError(f"no lane connects station {a.name!r} to {b.name!r}")
    leaves = search({a.node: (a.direction,)}, {b.node: BOTH_WAYS})
    arrives = search({a.node: BOTH_WAYS}, {b.node: (b.direction,)})
    way_a, way_b = compass(a.heading_rad), compass(b.heading_rad)
    if not leaves and not arrives and not search({a.node: BOTH_WAYS}, {b.node: BOTH_WAYS}):
        return RouteError(
            f"every lane route from {a.name} to {b.name} would turn the patient around on a "
            "tape, and no marked turn-around area lies on the way"
        )
    if not leaves:
        return RouteError(
            f"{a.name}'s chair faces {way_a} along lane {a.lane_id!r}; no towing route leaves "
            f"it travelling {way_a}{_why(graph, a, ahead=True)}",
            at="start",
        )
    if not arrives:
        return RouteError(
            f"{b.name} faces {way_b} along lane {b.lane_id!r}; no towing route arrives "
            f"travelling {way_b}{_why(graph, b, ahead=False)}",
            at="goal",
        )
    return RouteError(
        f"no towing route leaves {a.name} travelling {way_a} and arrives at {b.name} "
        f"travelling {way_b} without turning the patient around on a tape, and no marked "
        "turn-around area lies on the way",
        at="goal",
    )


def _why(graph: LaneGraph, end: TowingEnd, *, ahead: bool) -> str:
    """Why the part of the station's lane ahead of (or behind) it leads nowhere."""
    sign = end.direction if ahead else -end.direction
    part = [
        i for i in graph.lane_nodes[end.lane_id] if (graph.nodes[i].s_m - end.s_m) * sign > MERGE_M
    ]
    side = compass(end.heading_rad if ahead else end.heading_rad + math.pi)
    if any(_connects(graph, i) for i in part):
        if ahead:
            return " (every route that way would need a U-turn with the patient on board)"
        return f" (every route in from the {side} would need a U-turn with the patient on board)"
    length = graph.geometry[end.lane_id].length_m
    to_end = max(0.0, length - end.s_m if sign > 0 else end.s_m)
    if to_end < END_HERE_M:
        return " (the lane ends there and meets no other lane)"
    where = "ahead" if ahead else "behind the station"
    return f" (the lane's {side} end, {to_end:.1f} m {where}, meets no other lane)"


def _connects(graph: LaneGraph, node: int) -> bool:
    return node in graph.turnaround_node or any(e.kind == "transfer" for e in graph.adjacency[node])
