"""A simulator's floor for the dashboard: its people and parked objects, polled.

A simulator that publishes its world (``harness.fleet.floor_publisher``) serves the
``protocol.floor_objects.FloorSnapshot`` JSON at a URL; ``FloorFeed`` reads it a few
times a second into the ``FleetView`` (``set_floor``), which the scene draws while
it is fresh (``web.floor_overlay``). A real deployment has no such feed: its
dashboard shows only what the robots report blocks them.
"""

from __future__ import annotations

import asyncio
import logging
import time
from collections.abc import Callable

import httpx
from pydantic import ValidationError

from protocol.floor_objects import FloorSnapshot
from web.fleet_view import FleetView

log = logging.getLogger("towfleet.dashboard")
POLL_S = 0.25  # [s] between two reads: people walk 0.35 m meanwhile at most


class FloorFeed:
    """Poll ``url`` and hand each snapshot to ``on_snapshot`` (the view's ``set_floor``
    on the dashboard's loop); a failure is logged once until a read succeeds again."""

    def __init__(
        self,
        url: str,
        view: FleetView,
        *,
        poll_s: float = POLL_S,
        clock: Callable[[], float] = time.monotonic,
        transport: httpx.AsyncBaseTransport | None = None,
    ) -> None:
        if not url.startswith(("http://", "https://")):
            raise ValueError(f"floor_feed: {url!r} is not an http(s):// URL")
        self.url = url
        self.view = view
        self.poll_s = poll_s
        self.clock = clock
        self.reads = 0
        self._transport = transport
        self._failing: str | None = None

    async def run(self) -> None:
        """Read until cancelled."""
        async with httpx.AsyncClient(timeout=2.0, transport=self._transport) as http:
            while True:
                await self.read_once(http)
                await asyncio.sleep(self.poll_s)

    async def read_once(self, http: httpx.AsyncClient) -> bool:
        """One read; True when the view got a snapshot."""
        try:
            response = await http.get(self.url)
            response.raise_for_status()
            snapshot = FloorSnapshot.model_validate_json(response.content)
        except (httpx.HTTPError, ValidationError) as exc:
            reason = f"{type(exc).__name__}: {exc}".splitlines()[0]
            if reason != self._failing:
                log.warning("floor feed %s not read: %s", self.url, reason)
                self._failing = reason
            return False
        self._failing = None
        self.reads += 1
        self.view.set_floor(snapshot, now_s=self.clock())
        return True
