"""``bench fleet``'s staff: rides requested over the dispatcher's public API so that
every robot of the fleet is kept busy."""

from __future__ import annotations

import random

import httpx

from harness.errors import HarnessError
from protocol.hospital_map import HospitalMap

AT_PICKUP = ("queued", "assigned", "to_pickup", "docking")  # the ride's chair waits there
ACTIVE = (*AT_PICKUP, "towing", "undocking", "stalled")  # ride statuses not yet ended


class FleetStaff:
    """Staff keeping the fleet busy: a chair waiting at every pickup whose last chair has
    left it, and no more open rides than robots (every robot can have one).

    A ride holds its pickup while it is queued, assigned, driving to it or docking, and
    for one more check once it is towing (the towed chair clears the pad first); then
    the next chair may be put there.
    """

    def __init__(
        self,
        staff: httpx.AsyncClient,
        hospital: HospitalMap,
        *,
        robots: int,
        seed: int,
    ) -> None:
        self.staff = staff
        self.pickups = [s.name for s in hospital.stations if s.kind == "pickup"]
        self.destinations = [s.name for s in hospital.stations if s.kind == "destination"]
        self.robots = robots
        self.rng = random.Random(f"fleet:{seed}")
        self.ride_ids: list[str] = []
        self._holding: dict[str, str] = {}  # pickup -> ride id whose chair may still be there
        self._left: set[str] = set()  # rides seen past their pickup once

    async def refill(self) -> None:
        active = await self._active_rides()
        for pickup, ride_id in list(self._holding.items()):
            status = active.get(ride_id)
            if status in AT_PICKUP:
                continue
            if status is not None and ride_id not in self._left:
                self._left.add(ride_id)  # towing: free the pad at the next check
                continue
            del self._holding[pickup]
        for pickup in self.pickups:
            if len(active) >= self.robots or pickup in self._holding:
                continue
            body = {"pickup": pickup, "destination": self.rng.choice(self.destinations)}
            r = await self.staff.post("/api/v1/rides", json=body)
            if r.status_code == 201:
                ride_id = str(r.json()["id"])
                self._holding[pickup] = ride_id
                self.ride_ids.append(ride_id)
                active[ride_id] = "queued"

    async def _active_rides(self) -> dict[str, str]:
        """Ride id -> status of every ride not yet ended (one list request per page)."""
        params: list[tuple[str, str | int | float | bool | None]] = [("status", s) for s in ACTIVE]
        params.append(("limit", 200))
        out: dict[str, str] = {}
        cursor: str | None = None
        while True:
            page = params + ([("cursor", cursor)] if cursor else [])
            r = await self.staff.get("/api/v1/rides", params=page)
            if r.status_code != 200:
                raise HarnessError(f"listing rides failed: HTTP {r.status_code} {r.text[:200]}")
            body = r.json()
            out.update({str(item["id"]): str(item["status"]) for item in body["items"]})
            cursor = body.get("next_cursor")
            if not cursor:
                return out
