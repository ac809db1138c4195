"""Headings along lanes: which way a robot travels at a node, and words for them.

A robot following lane L at arc length s in direction d (+1 along the lane's
polyline, -1 against it) heads h = atan2(t) for d = +1 and h + pi for d = -1,
with t the tangent. At a node the heading it *arrives* with is the tangent just
before the node and the heading it *leaves* with the tangent just after it, each
``PROBE_M`` away, so a sharp taped corner on the node counts as what it is: the
robot arrives along one segment and leaves along the other.
"""

from __future__ import annotations

import math
from typing import Literal

from protocol.geometry import wrap_angle
from routing.contacts import heading_at_s
from routing.graph import LaneGeometry

PROBE_M = 0.03  # [m] how far before / after a node its tangent is read
Direction = Literal[1, -1]
_COMPASS = [
    "east",
    "north-east",
    "north",
    "north-west",
    "west",
    "south-west",
    "south",
    "south-east",
]


def _along(geo: LaneGeometry, s_m: float, direction: int) -> float:
    s = min(max(s_m, 0.0), geo.length_m)
    h = heading_at_s(geo.points, geo.s_m, s)
    return h if direction > 0 else wrap_angle(h + math.pi)


def arrival_heading(geo: LaneGeometry, s_m: float, direction: int) -> float:
    """Heading (rad) of a robot reaching arc length ``s_m`` travelling ``direction``."""
    return _along(geo, s_m - direction * PROBE_M, direction)


def departure_heading(geo: LaneGeometry, s_m: float, direction: int) -> float:
    """Heading (rad) of a robot leaving arc length ``s_m`` travelling ``direction``."""
    return _along(geo, s_m + direction * PROBE_M, direction)


def direction_facing(geo: LaneGeometry, s_m: float, yaw_rad: float) -> Direction:
    """The direction along the lane at ``s_m`` closer to heading ``yaw_rad``.

    A station's yaw lies within 5 degrees of its lane's direction or the reverse
    (docs/map-format.md), so for a station this is never a close call.
    """
    ahead = math.cos(yaw_rad - _along(geo, s_m, 1))
    return 1 if ahead >= 0.0 else -1


def compass(heading_rad: float) -> str:
    """The nearest of eight compass words, reading the map with +x east and +y north."""
    sector = round(wrap_angle(heading_rad) / (math.pi / 4)) % 8
    return _COMPASS[sector]
