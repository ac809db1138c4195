"""The floor plan of a generated hospital, in its canonical frame.

Canonical frame (``maps.generate.frame`` turns it into the map's): a lobby at the
west end, one corridor running east from it, and rooms along the corridor, north of
it and (on floors deep enough) south of it::

    y=Ly-0.5 +--------+--------+--------+-------+
             |        | room   | room   | room  |
             | lobby  +-door---+--door--+-door--+  corridor wall y = yc + hw
             |          corridor, tapes along y = yc
             |        +--door--+-door---+-------+  corridor wall y = yc - hw
             |        | room   | room   | room  |
    y=0.5    +--------+--------+--------+-------+
           x=0.5     x=lobby_x1                x=Lx-0.5
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

import numpy as np

OUTER_M = 0.5  # [m] outer walls stand this far inside the floor edge
ROOM_WIDTH_M = (7.0, 10.0)  # [m] along the corridor
ROOM_MIN_DEPTH_M = 7.0  # [m] from the corridor wall to the outer wall
CORRIDOR_HALF_WIDTH_M = (1.6, 2.1)  # [m] centre line to wall
LOBBY_WIDTH_M = (8.0, 11.0)  # [m] west edge to the corridor's start
TWO_SIDED_MIN_DEPTH_M = 2 * (OUTER_M + ROOM_MIN_DEPTH_M) + 2 * CORRIDOR_HALF_WIDTH_M[1]


@dataclass(frozen=True, slots=True)
class Room:
    """A room off the corridor: ``side`` +1 north of it, -1 south; x0 < x1, y0 < y1."""

    side: int
    x0: float
    x1: float
    y0: float
    y1: float

    @property
    def wall_y(self) -> float:
        """The y of the corridor wall the room's door is in."""
        return self.y0 if self.side > 0 else self.y1

    @property
    def depth_m(self) -> float:
        return self.y1 - self.y0

    def contains(self, x: float, y: float, margin_m: float) -> bool:
        return (
            self.x0 + margin_m <= x <= self.x1 - margin_m
            and self.y0 + margin_m <= y <= self.y1 - margin_m
        )


@dataclass(frozen=True, slots=True)
class Plan:
    """Extent, corridor and rooms of a floor (metres, canonical frame)."""

    size_m: tuple[float, float]
    yc: float  # corridor centre line
    hw: float  # corridor half width
    lobby_x1: float  # where the lobby ends and the corridor begins
    rooms: tuple[Room, ...]

    @property
    def two_sided(self) -> bool:
        return any(r.side < 0 for r in self.rooms)

    @property
    def corridor_x1(self) -> float:
        return self.size_m[0] - OUTER_M

    @property
    def lobby(self) -> tuple[float, float, float, float]:
        """(x0, y0, x1, y1) of the lobby."""
        return (OUTER_M, OUTER_M, self.lobby_x1, self.size_m[1] - OUTER_M)


def plan_floor(size_m: tuple[float, float], rng: np.random.Generator) -> Plan:
    """A corridor with rooms off it for a floor of ``size_m`` (x the longer side)."""
    lx, ly = size_m
    hw = float(rng.uniform(*CORRIDOR_HALF_WIDTH_M))
    lobby_x1 = float(rng.uniform(*LOBBY_WIDTH_M))
    if ly >= TWO_SIDED_MIN_DEPTH_M:
        lo = OUTER_M + ROOM_MIN_DEPTH_M + hw
        yc = float(rng.uniform(lo, ly - lo))
        sides = [(+1, yc + hw, ly - OUTER_M), (-1, OUTER_M, yc - hw)]
    else:
        yc = OUTER_M + hw  # the corridor runs along the south outer wall
        sides = [(+1, yc + hw, ly - OUTER_M)]
    rooms = [
        Room(side, x0, x1, y0, y1)
        for side, y0, y1 in sides
        for x0, x1 in _split_along(lobby_x1, lx - OUTER_M, rng)
    ]
    return Plan((lx, ly), yc, hw, lobby_x1, tuple(rooms))


def _split_along(x0: float, x1: float, rng: np.random.Generator) -> list[tuple[float, float]]:
    """Room extents from x0 to x1, each ROOM_WIDTH_M wide; the last takes the rest."""
    edges = [x0]
    while x1 - edges[-1] >= 2 * ROOM_WIDTH_M[0]:
        edges.append(edges[-1] + float(rng.uniform(*ROOM_WIDTH_M)))
    if x1 - edges[-1] < ROOM_WIDTH_M[0] and len(edges) > 1:
        edges.pop()  # too narrow a last room: the one before it grows
    edges.append(x1)
    return [(a, b) for a, b in itertools.pairwise(edges)]
