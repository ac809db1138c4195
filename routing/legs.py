"""From a graph path to legs: merge runs along one lane, attach turn hints."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Literal

from protocol.geometry import wrap_angle
from routing.contacts import heading_at_s
from routing.graph import LaneGeometry, Node
from routing.route import Leg, TurnHint, TurnKind
from routing.search import StepKind

TURN_MIN_RAD = math.radians(30.0)  # [rad] a heading change below this at a transfer is "straight"
HINT_CLEARANCE_M = 0.3  # [m] junction hints this close to a corner or a leg end are redundant


def leg_spans(nodes: Sequence[Node], kinds: Sequence[StepKind]) -> list[tuple[str, float, float]]:
    """(lane_id, start_s, end_s) for each maximal run of lane edges on one lane, one way.

    ``kinds[i]`` is the edge from ``nodes[i]`` to ``nodes[i + 1]``; transfers and
    turn-arounds end a run.
    """
    spans: list[tuple[str, float, float]] = []
    open_span: tuple[str, float, float] | None = None
    for a, b, kind in zip(nodes[:-1], nodes[1:], kinds, strict=True):
        if kind != "lane":
            if open_span:
                spans.append(open_span)
            open_span = None
            continue
        same_way = open_span is not None and (open_span[2] - open_span[1]) * (b.s_m - a.s_m) > 0
        if open_span and open_span[0] == a.lane_id and same_way and open_span[2] == a.s_m:
            open_span = (a.lane_id, open_span[1], b.s_m)
        else:
            if open_span:
                spans.append(open_span)
            open_span = (a.lane_id, a.s_m, b.s_m)
    if open_span:
        spans.append(open_span)
    return spans


def travel_heading(geo: LaneGeometry, s_m: float, direction: int) -> float:
    """Heading (rad) of a robot following the lane at ``s_m`` in ``direction``."""
    h = heading_at_s(geo.points, geo.s_m, s_m)
    return h if direction > 0 else wrap_angle(h + math.pi)


def classify_turn(turn_rad: float) -> TurnKind:
    if turn_rad >= TURN_MIN_RAD:
        return "left"
    if turn_rad <= -TURN_MIN_RAD:
        return "right"
    return "straight"


def lane_hints(geo: LaneGeometry, start_s: float, end_s: float, direction: int) -> list[TurnHint]:
    """Corners and junctions strictly inside the leg, in lane s coordinates.

    A corner turning left along the polyline turns right when driven against it.
    Junctions passed without transferring are "straight" (do not take the branch).
    """
    lo, hi = min(start_s, end_s), max(start_s, end_s)
    inside = [(s, t) for s, t in geo.corners if lo + 0.05 < s < hi - 0.05]
    hints = [TurnHint(s, classify_turn(t * direction)) for s, t in inside]
    for s in geo.junctions:
        clear_of_corners = all(abs(s - c) > HINT_CLEARANCE_M for c, _ in inside)
        if lo + HINT_CLEARANCE_M < s < hi - HINT_CLEARANCE_M and clear_of_corners:
            hints.append(TurnHint(s, "straight"))
    return hints


def make_legs(
    geometry: dict[str, LaneGeometry], spans: Sequence[tuple[str, float, float]]
) -> tuple[Leg, ...]:
    """Legs with turn hints; a leg followed by another ends with the transfer's turn."""
    legs = []
    for i, (lane_id, start_s, end_s) in enumerate(spans):
        geo = geometry[lane_id]
        direction: Literal[1, -1] = 1 if end_s > start_s else -1
        hints = lane_hints(geo, start_s, end_s, direction)
        if i + 1 < len(spans):
            nxt_lane, nxt_start, nxt_end = spans[i + 1]
            nxt_dir = 1 if nxt_end > nxt_start else -1
            turn = wrap_angle(
                travel_heading(geometry[nxt_lane], nxt_start, nxt_dir)
                - travel_heading(geo, end_s, direction)
            )
            hints = [h for h in hints if abs(h.s_m - end_s) > HINT_CLEARANCE_M]
            hints.append(TurnHint(end_s, classify_turn(turn)))
        hints.sort(key=lambda h: h.s_m * direction)
        legs.append(
            Leg(
                lane_id=lane_id,
                color=geo.lane.color,
                start_xy=geo.xy(start_s),
                end_xy=geo.xy(end_s),
                start_s_m=start_s,
                end_s_m=end_s,
                distance_m=abs(end_s - start_s),
                direction=direction,
                turns=tuple(hints),
            )
        )
    return tuple(legs)
