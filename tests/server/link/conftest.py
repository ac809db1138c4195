"""Fixtures: a token database, a recording listener, a loopback dispatcher (its hub's
timers on the event loop's clock, or on a ``ManualClock`` the test moves)."""

from __future__ import annotations

import asyncio
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

import pytest
from link_loopback import FAST_LINK, LoopbackDispatcher, RecordingListener, Tokens
from manual_clock import ManualClock

from protocol.link_clock import LOOP_CLOCK, LinkClock
from server.db.session import Database
from server.link import LinkHub
from server.security import create_token


@pytest.fixture(scope="session")
def token_db(tmp_path_factory: pytest.TempPathFactory) -> tuple[str, Tokens]:
    """A migrated SQLite database holding agent tokens of r1 and r2 and a staff token."""
    url = f"sqlite:///{Path(tmp_path_factory.mktemp('link')) / 'tokens.db'}"

    async def setup() -> Tokens:
        db = Database(url)
        await db.migrate()
        async with db.write() as session:
            _, r1 = await create_token(session, role="agent", robot_id="r1")
            _, r2 = await create_token(session, role="agent", robot_id="r2")
            _, staff = await create_token(session, role="staff")
        await db.dispose()
        return Tokens(r1, r2, staff)

    return url, asyncio.run(setup())


@pytest.fixture
def tokens(token_db: tuple[str, Tokens]) -> Tokens:
    return token_db[1]


@pytest.fixture
def listener() -> RecordingListener:
    return RecordingListener()


@pytest.fixture
def clock() -> ManualClock:
    return ManualClock()


@asynccontextmanager
async def loopback(
    token_db: tuple[str, Tokens], listener: RecordingListener, clock: LinkClock
) -> AsyncIterator[LoopbackDispatcher]:
    db = Database(token_db[0])
    server = LoopbackDispatcher(LinkHub(listener, db.read, settings=FAST_LINK, clock=clock))
    await server.start()
    try:
        yield server
    finally:
        await server.stop()
        await db.dispose()


@pytest.fixture
async def dispatcher(
    token_db: tuple[str, Tokens], listener: RecordingListener
) -> AsyncIterator[LoopbackDispatcher]:
    async with loopback(token_db, listener, LOOP_CLOCK) as server:
        yield server


@pytest.fixture
async def clocked_dispatcher(
    token_db: tuple[str, Tokens], listener: RecordingListener, clock: ManualClock
) -> AsyncIterator[LoopbackDispatcher]:
    """The hub's hello timeout, heartbeats and heartbeat timeout run on ``clock``."""
    async with loopback(token_db, listener, clock) as server:
        yield server
