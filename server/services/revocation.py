"""Closing the live WebSockets of revoked tokens: agent links (4410), event streams (4401).

A request's token is checked against ``TokenCache``, so a revoked token stops
working within ``token_cache_ttl_s``. A WebSocket checks its token only when it
opens; so every ``interval_s`` (that same TTL) the dispatcher looks up the
tokens its open sockets were opened with and closes those revoked or gone since,
which keeps the promise for sockets too: revoked, cut off within the TTL.
"""

from __future__ import annotations

import logging

from protocol.link_clock import LOOP_CLOCK, LinkClock
from server.db.session import Database
from server.link import LinkHub
from server.security import valid_token_ids
from server.services.event_bus import EventBus

log = logging.getLogger("towfleet.dispatcher")
MIN_INTERVAL_S = 0.5  # [s] a TTL of 0 (no cache) must not turn the sweep into a busy loop
REVOKED_REASON = "token revoked"


class RevocationSweep:
    def __init__(
        self,
        *,
        db: Database,
        hub: LinkHub,
        bus: EventBus,
        interval_s: float,
        clock: LinkClock = LOOP_CLOCK,
    ) -> None:
        self.db = db
        self.hub = hub
        self.bus = bus
        self.interval_s = max(interval_s, MIN_INTERVAL_S)
        self.clock = clock

    async def run(self) -> None:
        """Sweep every ``interval_s`` until cancelled; a failed sweep is retried next time."""
        while True:
            await self.clock.sleep(self.interval_s)
            try:
                await self.sweep()
            except Exception:
                log.exception("checking the tokens of open WebSockets failed; retrying")

    async def sweep(self) -> set[str]:
        """Close every open link and event stream of a revoked token; their token ids."""
        links = self.hub.link_tokens()
        in_use = set(links.values()) | self.bus.token_ids()
        if not in_use:
            return set()
        async with self.db.read() as session:
            revoked = in_use - await valid_token_ids(session, in_use)
        for robot_id, token_id in links.items():
            if token_id in revoked:
                log.info(
                    "robot %s: agent link closed, its token %s was revoked", robot_id, token_id
                )
                await self.hub.disconnect(robot_id, reason=REVOKED_REASON)
        closed = self.bus.revoke(revoked)
        if closed:
            log.info("%d event streams closed: their tokens were revoked", closed)
        return revoked
