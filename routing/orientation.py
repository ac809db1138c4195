"""Which way stations face, and which turn-arounds to mark, so every towing ride has a route.

A pickup faces the way its rides leave and a destination the way they arrive
(docs/map-format.md, "Stations"); which way that is depends on the lane graph, so
``orient_for_towing`` asks the towing search itself (``RoutePlanner.can_tow``,
``routing.towing_search``) rather than a second copy of its rules.

For a pickup a and a destination b that lanes join (a *ride*), W(a, b) is the set of
lane directions (d_a, d_b), each +1 or -1 along the station's lane, between which a
towing route exists: four searches. One direction d_s per station serves the ride
when (d_a, d_b) is in W(a, b). The directions are chosen on the lanes alone, greedily:

1. each destination b the direction e the most pickups can arrive in,
   |{a : (d, e) in W(a, b) for some d}|;
2. each pickup a the direction that then serves the most of its rides;

a tie keeps the station's own yaw. A ride still unserved would have to turn the chair
round on the way: of the candidate ``sites`` (turn-around areas the caller has room
for), the one under which the towing search serves the most of those rides (a tie:
the earlier site) is marked, then the next, until every ride is served or no site
serves one more. Turn-arounds come last, as in the planner, which takes one only
where no route goes without.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from protocol.hospital_map import HospitalMap, Turnaround
from routing.errors import RouteError
from routing.headings import Direction, direction_facing
from routing.planner import RoutePlanner

BOTH_WAYS: tuple[Direction, Direction] = (1, -1)
Ride = tuple[str, str]  # (pickup, destination)
Ways = dict[Ride, set[tuple[Direction, Direction]]]  # W(a, b) of the module docstring


@dataclass(frozen=True)
class Orientation:
    """What ``orient_for_towing`` advises for a map."""

    turned: tuple[str, ...]  # pickups and destinations to face the other way along their lane
    turnarounds: tuple[int, ...]  # indices into the candidate sites to mark, in the order chosen
    unserved: tuple[Ride, ...]  # rides without a towing route even so


def orient_for_towing(hospital: HospitalMap, sites: Sequence[Turnaround] = ()) -> Orientation:
    """The stations to turn round and the ``sites`` to mark (module docstring) so that a
    towing route serves every ride; the map's own turn-arounds count as marked."""
    planner = RoutePlanner(hospital)
    own = _own_directions(hospital, planner)
    rides = _rides(hospital, planner)
    ways: Ways = {ride: _ways(planner, ride) for ride in rides}
    directions = _choose(ways, own)
    unserved = [ride for ride in rides if _pair(directions, ride) not in ways[ride]]
    marked: list[int] = []
    while unserved:
        served = {
            i: _served(_with_sites(hospital, sites, [*marked, i]), unserved, directions)
            for i in range(len(sites))
            if i not in marked
        }
        best = max(served, key=lambda i: (len(served[i]), -i), default=None)
        if best is None or not served[best]:
            break
        marked.append(best)
        unserved = [ride for ride in unserved if ride not in served[best]]
    turned = tuple(name for name, d in directions.items() if d != own[name])
    return Orientation(turned, tuple(marked), tuple(unserved))


def _own_directions(hospital: HospitalMap, planner: RoutePlanner) -> dict[str, Direction]:
    """The lane direction each pickup and destination faces now."""
    out: dict[str, Direction] = {}
    for st in hospital.stations:
        if st.kind in ("pickup", "destination"):
            lane_id, s_m = planner.graph.station_at[st.name]
            out[st.name] = direction_facing(planner.graph.geometry[lane_id], s_m, st.pose.yaw_rad)
    return out


def _rides(hospital: HospitalMap, planner: RoutePlanner) -> list[Ride]:
    """Every (pickup, destination) that lanes join, whichever way a robot drives them."""
    pickups = [st.name for st in hospital.stations if st.kind == "pickup"]
    goals = [st.name for st in hospital.stations if st.kind == "destination"]
    out = []
    for a in pickups:
        for b in goals:
            try:
                planner.plan(a, b, mode="any")
            except RouteError:
                continue  # not joined: the dispatcher refuses it, no yaw changes that
            out.append((a, b))
    return out


def _ways(planner: RoutePlanner, ride: Ride) -> set[tuple[Direction, Direction]]:
    a, b = ride
    return {
        (d, e) for d in BOTH_WAYS for e in BOTH_WAYS if planner.can_tow(a, b, leaving=d, arriving=e)
    }


def _choose(ways: Ways, own: dict[str, Direction]) -> dict[str, Direction]:
    """Destinations first, by the pickups that can arrive their way; then pickups, by
    the rides they serve; a tie keeps the station's own direction."""
    chosen: dict[str, Direction] = {}
    for b in dict.fromkeys(b for _, b in ways):
        scores = [_arrivals(ways, b, e) for e in (own[b], _other(own[b]))]
        chosen[b] = _best(own[b], scores)
    for a in dict.fromkeys(a for a, _ in ways):
        scores = [_departures(ways, chosen, a, d) for d in (own[a], _other(own[a]))]
        chosen[a] = _best(own[a], scores)
    return {name: chosen.get(name, d) for name, d in own.items()}


def _arrivals(ways: Ways, goal: str, e: Direction) -> int:
    return sum(any(arrive == e for _, arrive in w) for (_, b), w in ways.items() if b == goal)


def _departures(ways: Ways, chosen: dict[str, Direction], start: str, d: Direction) -> int:
    return sum((d, chosen[b]) in w for (a, b), w in ways.items() if a == start)


def _best(own: Direction, scores: list[int]) -> Direction:
    """``own`` unless the other direction scores more (``scores``: own's, the other's)."""
    return _other(own) if scores[1] > scores[0] else own


def _other(d: Direction) -> Direction:
    return -1 if d == 1 else 1


def _pair(directions: dict[str, Direction], ride: Ride) -> tuple[Direction, Direction]:
    return directions[ride[0]], directions[ride[1]]


def _served(
    hospital: HospitalMap, rides: list[Ride], directions: dict[str, Direction]
) -> list[Ride]:
    """The rides a towing route serves on ``hospital`` with the chosen directions."""
    planner = RoutePlanner(hospital)
    return [
        (a, b)
        for a, b in rides
        if planner.can_tow(a, b, leaving=directions[a], arriving=directions[b])
    ]


def _with_sites(
    hospital: HospitalMap, sites: Sequence[Turnaround], marked: list[int]
) -> HospitalMap:
    """``hospital`` with the ``marked`` sites added to its turn-arounds."""
    extra = [sites[i] for i in marked]
    return hospital.model_copy(update={"turnarounds": [*hospital.turnarounds, *extra]})
