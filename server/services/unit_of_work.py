"""A write transaction that publishes its events only once it has committed.

Dashboards must never see a state the database then rolls back, so services
queue events on the ``Unit`` and ``unit_of_work`` hands them to the bus after
the commit succeeds.
"""

from __future__ import annotations

import logging
from collections.abc import AsyncIterator, Awaitable, Callable
from contextlib import asynccontextmanager
from dataclasses import dataclass, field
from typing import Any

from sqlalchemy.ext.asyncio import AsyncSession

from server.db.session import Database
from server.services.event_bus import EventBus, EventType

Render = Callable[[], dict[str, Any]]
AfterCommit = Callable[[], Awaitable[object]]
log = logging.getLogger("towfleet.dispatcher")


@dataclass
class Unit:
    session: AsyncSession
    dialect: str
    _pending: dict[tuple[EventType, str], Render] = field(default_factory=dict)
    after_commit: list[AfterCommit] = field(default_factory=list)

    @property
    def locks_rows(self) -> bool:
        """PostgreSQL needs ``FOR UPDATE``; SQLite writes are already serial."""
        return self.dialect == "postgresql"

    def later(self, hook: AfterCommit) -> None:
        """Run ``hook`` once the transaction has committed (sends to agents go here)."""
        self.after_commit.append(hook)

    def emit(self, type_: EventType, key: str, render: Render) -> None:
        """Queue an event; rendered after commit, once per (type, key) per transaction."""
        self._pending[(type_, key)] = render


@asynccontextmanager
async def unit_of_work(db: Database, bus: EventBus) -> AsyncIterator[Unit]:
    async with db.write() as session:
        unit = Unit(session, db.dialect)
        yield unit
    for (type_, _key), render in unit._pending.items():
        bus.publish(type_, render())
    for hook in unit.after_commit:
        # Sending to an agent after the commit; a failure must not undo the stored change.
        try:
            await hook()
        except Exception:
            log.exception("after-commit action failed")
