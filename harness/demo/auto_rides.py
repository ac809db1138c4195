"""Rides requested now and then so the demo floor is alive (``--auto-rides``).

Like a busy morning: every ``period_s`` (give or take a third), when fewer rides
are open than there are robots, a ride from a random pickup station to a random
destination, now and then urgent, with a random wheelchair of the catalog. The
sequence is seeded, so two demos with the same seed ask for the same rides.
"""

from __future__ import annotations

import asyncio
import random
from collections.abc import Callable
from dataclasses import dataclass

from protocol.hospital_map import HospitalMap
from protocol.robot import WHEELCHAIR_CATALOG, DockSpec
from web.client import DispatcherClient, DispatcherError
from web.models import RideRequest
from web.parts import fits_expander
from web.status import ride_is_terminal

URGENT_SHARE = 0.15  # one ride in about seven is urgent
DOCKABLE = sorted(n for n, m in WHEELCHAIR_CATALOG.items() if fits_expander(m, DockSpec()))


@dataclass(frozen=True)
class AutoRideSpec:
    period_s: float = 20.0  # [s] mean time between two requests
    open_per_robot: float = 1.0  # stop asking while this many rides per robot are open


def choose_ride(hmap: HospitalMap, rng: random.Random, *, busy: set[str]) -> RideRequest | None:
    """A ride from a pickup no open ride is using to a destination, with a chair the
    robots can dock (a demo shows rides, not the one model that never fits); None if
    every pickup is taken (or the map has no pickup or no destination station)."""
    pickups = [s.name for s in hmap.stations if s.kind == "pickup" and s.name not in busy]
    destinations = [s.name for s in hmap.stations if s.kind == "destination"]
    if not pickups or not destinations:
        return None
    return RideRequest(
        pickup=rng.choice(pickups),
        destination=rng.choice(destinations),
        priority="urgent" if rng.random() < URGENT_SHARE else "normal",
        wheelchair_model=rng.choice(DOCKABLE),
    )


class AutoRides:
    def __init__(
        self,
        client: DispatcherClient,
        hmap: HospitalMap,
        *,
        robots: int,
        seed: int,
        spec: AutoRideSpec = AutoRideSpec(),
        report: Callable[[str], None],
    ) -> None:
        self.client = client
        self.hmap = hmap
        self.robots = robots
        self.rng = random.Random(seed)
        self.spec = spec
        self.report = report
        self.requested = 0

    async def tick(self) -> bool:
        """One chance to request a ride; True if one was requested."""
        rides = [
            r for r in await self.client.read_rides(limit=200) if not ride_is_terminal(r.status)
        ]
        if len(rides) >= self.spec.open_per_robot * self.robots:
            return False
        request = choose_ride(self.hmap, self.rng, busy={r.pickup for r in rides})
        if request is None:
            return False
        # the demo's own staff token both reads and requests (this is no dashboard)
        ride = await self.client.create_ride(request, bearer=self.client.read_token or "")
        self.requested += 1
        urgent = " URGENT" if request.priority == "urgent" else ""
        self.report(
            f"auto ride {ride.id}{urgent}: {ride.pickup} → {ride.destination} "
            f"({request.wheelchair_model})"
        )
        return True

    async def run(self) -> None:
        """Until cancelled; a refused or failed request is reported and retried later."""
        while True:
            try:
                await self.tick()
            except DispatcherError as exc:
                self.report(f"auto ride not requested: {exc.reason}")
            wait_s = self.spec.period_s * self.rng.uniform(2 / 3, 4 / 3)
            await asyncio.sleep(wait_s)
