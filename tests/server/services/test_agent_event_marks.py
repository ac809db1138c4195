"""An agent event's seq mark commits in the event's own transaction, or not at all."""

from __future__ import annotations

from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import pytest
from server_kit import DatabaseTarget
from sqlalchemy import select

from protocol.agent_link import Event
from protocol.hospital_map import HospitalMap
from server.db.models import AgentEventMark, AuditEntry, Robot
from server.services.agent_event_marks import DbEventSeqStore
from server.services.dispatcher import Dispatcher
from server.services.unit_of_work import Unit
from server.settings import Settings


def _event(seq: int) -> Event:
    return Event(
        robot_id="tow-1",
        agent_session="s1",
        seq=seq,
        kind="lane_lost",
        order_id="o-1",
        reason="no tape",
    )


@asynccontextmanager
async def dispatcher(target: DatabaseTarget, hospital: HospitalMap) -> AsyncIterator[Dispatcher]:
    settings = Settings(database_url=target.url, database_schema=target.schema)
    d = Dispatcher(settings, hospital, db=target.database())
    await d.start(run_loop=False)
    try:
        yield d
    finally:
        await d.stop()


async def test_the_mark_and_the_effects_commit_together_and_the_hub_writes_nothing_more(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with dispatcher(database, ward) as d:
        await d.listener.on_event("tow-1", _event(1))
        writes = 0
        real_write = d.db.write

        @asynccontextmanager
        async def counting_write():  # type: ignore[no-untyped-def]
            nonlocal writes
            writes += 1
            async with real_write() as session:
                yield session

        d.db.write = counting_write  # type: ignore[method-assign]
        await d.event_marks.mark_applied("tow-1", "s1", 1)  # what the hub calls next
        assert writes == 0
        async with d.db.read() as session:
            mark = await session.get(AgentEventMark, "tow-1")
            robot = await session.get(Robot, "tow-1")
        assert mark is not None and (mark.agent_session, mark.seq) == ("s1", 1)
        assert robot is not None  # the event's effect: the robot registered by it
        # A new process (a restart) reads the mark from the database.
        assert await DbEventSeqStore(d.db).last_applied("tow-1", "s1") == 1


async def test_an_event_whose_effects_fail_leaves_no_mark_so_it_is_applied_again(
    database: DatabaseTarget, ward: HospitalMap, monkeypatch: pytest.MonkeyPatch
) -> None:
    async with dispatcher(database, ward) as d:
        real_apply = d.listener._apply_event

        async def crash(unit: Unit, robot_id: str, event: Event) -> None:
            await real_apply(unit, robot_id, event)
            await unit.session.flush()  # the effects are written, not yet committed
            raise RuntimeError("dispatcher died mid-event")

        monkeypatch.setattr(d.listener, "_apply_event", crash)
        with pytest.raises(RuntimeError, match="died mid-event"):
            await d.listener.on_event("tow-1", _event(1))
        async with d.db.read() as session:
            assert await session.get(AgentEventMark, "tow-1") is None
            assert await session.get(Robot, "tow-1") is None
        assert await d.event_marks.last_applied("tow-1", "s1") == 0
        assert await DbEventSeqStore(d.db).last_applied("tow-1", "s1") == 0
        monkeypatch.setattr(d.listener, "_apply_event", real_apply)
        await d.listener.on_event("tow-1", _event(1))  # the agent sends it again
        async with d.db.read() as session:
            mark = await session.get(AgentEventMark, "tow-1")
            rows = (
                await session.scalars(
                    select(AuditEntry.reason).where(AuditEntry.entity_id == "tow-1")
                )
            ).all()
        assert mark is not None and mark.seq == 1
        assert rows == ["registered"]  # applied once
