"""Which ride a seed drives on a floor nobody chose: one the dispatcher would accept.

On the demo map every pickup -> destination pair tows (``pick_demo_ride``). On a
generated floor some pairs have no towing route that leaves the pickup the way its
chair faces and arrives the way the destination faces, and the dispatcher refuses
those at the door (a 422); so a bench ride there is drawn from the pairs that route,
with a robot start (depot or charger) that reaches the pickup.
"""

from __future__ import annotations

import random

from protocol.hospital_map import HospitalMap
from routing import RouteError, plan_route

Ride = tuple[str, str, str]  # (robot start, pickup, destination)


class NoRoutableRide(ValueError):
    """A floor without one ride the dispatcher would accept."""


def routable_rides(hospital: HospitalMap) -> list[Ride]:
    """Every (start, pickup, destination) whose two legs route, sorted."""
    names = {kind: sorted(s.name for s in hospital.stations if s.kind == kind)
             for kind in ("pickup", "destination", "depot", "charger")}  # fmt: skip
    starts = names["depot"] + names["charger"]
    rides: list[Ride] = []
    for pickup in names["pickup"]:
        reach = [s for s in starts if _routes(hospital, s, pickup, "any")]
        for destination in names["destination"]:
            if reach and _routes(hospital, pickup, destination, "towing"):
                rides += [(start, pickup, destination) for start in reach]
    return sorted(rides)


def _routes(hospital: HospitalMap, start: str, goal: str, mode: str) -> bool:
    try:
        plan_route(hospital, start, goal, mode=mode)  # type: ignore[arg-type]
    except RouteError:
        return False
    return True


def pick_routable_ride(hospital: HospitalMap, seed: int) -> Ride:
    """Ride ``seed``'s (start, pickup, destination): a seeded draw from ``routable_rides``,
    first the pickup, then the destination, then the start (so a floor with many
    chargers does not draw mostly its charger row's rides)."""
    rides = routable_rides(hospital)
    if not rides:
        raise NoRoutableRide(f"{hospital.name}: no pickup has a towing route to a destination")
    rng = random.Random(f"generated-ride:{seed}")
    pickup = rng.choice(sorted({r[1] for r in rides}))
    destination = rng.choice(sorted({r[2] for r in rides if r[1] == pickup}))
    start = rng.choice([r[0] for r in rides if r[1:] == (pickup, destination)])
    return start, pickup, destination
