"""A planned route: legs along single coloured lanes joined by transfers."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, NamedTuple

from routing.search import RouteMode

TurnKind = Literal["left", "right", "straight"]
TRANSFER_TIME_S = 2.0  # [s] slowing, stepping across to the next tape and re-acquiring it
# [s] a towed chair's half turn on the spot: pi at 0.3 rad/s, with 1 s ramps at 0.3 rad/s^2
TURNAROUND_TIME_S = 12.0


class TurnHint(NamedTuple):
    """What to do at arc length ``s_m`` of the leg's lane (a corner, junction or transfer)."""

    s_m: float
    turn: TurnKind


@dataclass(frozen=True)
class Leg:
    """Follow lane ``lane_id`` from ``start_s_m`` to ``end_s_m`` (arc lengths on that lane).

    ``direction`` is +1 along the lane's polyline (s increasing), -1 against it;
    ``distance_m`` = |end_s_m - start_s_m|, the arc length driven. ``turns`` are
    ordered along the travel direction; their ``s_m`` is on the lane's own s axis.
    """

    lane_id: str
    color: str
    start_xy: tuple[float, float]
    end_xy: tuple[float, float]
    start_s_m: float
    end_s_m: float
    distance_m: float
    direction: Literal[1, -1]
    turns: tuple[TurnHint, ...]


@dataclass(frozen=True)
class TurnAround:
    """The towed chair turns around on the spot at arc length ``s_m`` of lane ``lane_id``.

    ``area`` is the index of the map's turn-around area (``HospitalMap.turnarounds``)
    that gives the room. The legs before and after run along the same lane, opposite ways.
    """

    lane_id: str
    s_m: float
    xy: tuple[float, float]
    area: int


@dataclass(frozen=True)
class Route:
    """Legs in driving order; ``transfers`` counts lane changes (including one at the start).

    ``distance_m`` is the length driven: the legs plus the short steps between
    lanes at transfers. An empty ``legs`` means the robot is already at the goal.
    ``turnarounds`` (towing only) are where the route reverses in a marked
    turn-around area.
    """

    legs: tuple[Leg, ...]
    distance_m: float
    transfers: int
    mode: RouteMode
    goal: str
    turnarounds: tuple[TurnAround, ...] = ()

    @property
    def colors(self) -> tuple[str, ...]:
        """The colour of each leg, e.g. ("blue", "green")."""
        return tuple(leg.color for leg in self.legs)

    def eta_s(
        self,
        speed_mps: float,
        *,
        transfer_time_s: float = TRANSFER_TIME_S,
        turnaround_time_s: float = TURNAROUND_TIME_S,
    ) -> float:
        """Time to drive the route: t = D / v + T * t_transfer + U * t_turnaround."""
        if speed_mps <= 0:
            raise ValueError(f"speed_mps must be positive, got {speed_mps}")
        turns = len(self.turnarounds) * turnaround_time_s
        return self.distance_m / speed_mps + self.transfers * transfer_time_s + turns
