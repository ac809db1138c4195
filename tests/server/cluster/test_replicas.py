"""Two dispatcher replicas in one process on one PostgreSQL schema; one on SQLite only.

The replicas are real apps under uvicorn on loopback (``server_kit.running``); the
robot is ``ScriptedRobot`` over the real link client. Its link is held by the
follower, so every order of its ride travels leader -> database -> follower.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import re
from pathlib import Path

import pytest
from server_kit import DatabaseTarget, Kit, running
from sqlalchemy import select, text

from protocol.hospital_map import HospitalMap
from server.db.models import AgentLinkRow, AuditEntry
from server.db.session import Database, SecondServerError
from server.services.event_bus import Subscription

LIFECYCLE = ["queued", "assigned", "to_pickup", "docking", "towing", "undocking", "completed"]


async def ready(kit: Kit) -> dict[str, str]:
    return dict((await kit.http.get("/readyz")).json())


async def leads_within(kit: Kit, timeout_s: float) -> None:
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout_s
    while (await ready(kit))["fleet_loops"] != "leader":
        assert loop.time() < deadline, f"no takeover within {timeout_s} s"
        await asyncio.sleep(0.05)


@pytest.mark.slow
@pytest.mark.parametrize("database", ["postgresql"], indirect=True)
async def test_a_robot_on_the_follower_rides_and_the_follower_takes_over_when_the_leader_stops(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with contextlib.AsyncExitStack() as b_stack:
        a_stack = contextlib.AsyncExitStack()
        await a_stack.__aenter__()
        try:
            a = await a_stack.enter_async_context(running(database, ward))
            b = await b_stack.enter_async_context(running(database, ward, agents=("tow-1",)))
            assert ((await ready(a))["fleet_loops"], (await ready(b))["fleet_loops"]) == (
                "leader",
                "follower",
            )
            agent = await b.agent("tow-1", x=12.0, y=2.0)
            ride = await b.request_ride("Lobby", "Ward A")  # on the follower; A assigns it
            done = await b.ride_until(ride["id"], "completed")
            assert [e["to_status"] for e in done["events"]] == LIFECYCLE
            assert len(agent.orders) >= 1 and agent.orders[0].nodes[-1].station == "Ward A"
            async with b.dispatcher.db.read() as session:
                link = await session.get(AgentLinkRow, "tow-1")
            assert link is not None and link.replica == b.dispatcher.replica.id  # type: ignore[union-attr]
            # A's view: the robot is linked (to B), so A's watchdog leaves it alone
            robots = (await a.http.get("/api/v1/robots", headers=a.auth("admin"))).json()
            assert [(r["id"], r["status"]) for r in robots] == [("tow-1", "idle")]
        finally:
            await a_stack.aclose()  # A stops: its locks are released
        await leads_within(b, timeout_s=5.0)
        second = await b.request_ride("Lobby", "Ward A")
        await b.ride_until(second["id"], "completed")
        async with b.dispatcher.db.read() as session:
            rows = (
                await session.scalars(
                    select(AuditEntry).where(AuditEntry.entity == "replica").order_by(AuditEntry.id)
                )
            ).all()
        a_id, b_id = str(rows[0].entity_id), str(b.dispatcher.replica.id)  # type: ignore[union-attr]
        assert [(r.entity_id, r.to_status) for r in rows] == [(a_id, "leader"), (b_id, "leader")]
        assert rows[1].reason is not None
        assert f"taking over from replica {a_id}, whose lock was released" in rows[1].reason


async def leader_rows(kit: Kit) -> list[AuditEntry]:
    async with kit.dispatcher.db.read() as session:
        query = select(AuditEntry).where(AuditEntry.entity == "replica").order_by(AuditEntry.id)
        return list((await session.scalars(query)).all())


@pytest.mark.slow
@pytest.mark.parametrize("database", ["postgresql"], indirect=True)
async def test_a_leader_that_loses_its_database_connection_stops_leading(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward) as a, running(database, ward) as b:
        replica = a.dispatcher.replica
        assert replica is not None and replica.leader and replica._control is not None
        backend = replica._control.get_server_pid()
        async with b.dispatcher.db.write() as session:  # as a database failover would
            await session.execute(text("SELECT pg_terminate_backend(:pid)"), {"pid": backend})
        loop = asyncio.get_running_loop()
        deadline = loop.time() + 10.0
        while len(await leader_rows(a)) < 2:
            assert loop.time() < deadline, "nobody took the lead again"
            await asyncio.sleep(0.05)
        roles = {kit.port: (await ready(kit))["fleet_loops"] for kit in (a, b)}
        assert sorted(roles.values()) == ["follower", "leader"]  # whichever won the lock
        for kit in (a, b):  # only the leader runs the fleet loop
            assert (kit.dispatcher._task is not None) == (roles[kit.port] == "leader")
        rows = await leader_rows(a)
        assert rows[1].reason is not None
        assert ("taking over from replica" in rows[1].reason) or ("again" in rows[1].reason)


def test_a_second_server_on_one_sqlite_file_is_refused_with_the_reason(tmp_path: Path) -> None:
    first = Database(f"sqlite:///{tmp_path / 'towfleet.db'}")
    second = Database(f"sqlite:///{tmp_path / 'towfleet.db'}")
    claim = first.claim_sole_server()
    assert claim is not None
    with pytest.raises(SecondServerError, match=r"already served by another towfleet serve; "
                       r"SQLite serves one replica: run several on PostgreSQL"):  # fmt: skip
        second.claim_sole_server()
    claim.close()  # the first server stopped: the next may serve
    again = second.claim_sole_server()
    assert again is not None
    again.close()


async def _received(sub: Subscription, want: int, timeout_s: float) -> list[int]:
    """The ``n`` of every ``test.marker`` event ``sub`` gets until it has ``want`` of them."""
    got: list[int] = []
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout_s
    while len(got) < want and loop.time() < deadline:
        with contextlib.suppress(TimeoutError):
            event = await asyncio.wait_for(sub.queue.get(), deadline - loop.time())
            if event is not None and event.type == "ride.updated" and "marker" in event.data:
                got.append(int(event.data["marker"]))
    return got


@pytest.mark.slow
@pytest.mark.parametrize("database", ["postgresql"], indirect=True)
async def test_events_relayed_while_a_replica_lost_its_database_reach_it_once_back(
    database: DatabaseTarget, ward: HospitalMap, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO, logger="towfleet.cluster")
    async with running(database, ward) as a, running(database, ward) as b:
        ra, rb = a.dispatcher.replica, b.dispatcher.replica
        assert ra is not None and rb is not None
        loop = asyncio.get_running_loop()
        while ra.peers == 0:  # A relays only once it has seen B
            await ra.refresh_presence()
            await asyncio.sleep(0.05)
        sub = b.dispatcher.bus.subscribe()
        a.dispatcher.bus.publish("ride.updated", {"marker": 1})
        assert await _received(sub, 1, timeout_s=10.0) == [1]
        # B's control connection (its LISTEN) is cut, as a database failover would
        assert rb._control is not None
        backend = rb._control.get_server_pid()
        async with a.dispatcher.db.write() as session:
            await session.execute(text("SELECT pg_terminate_backend(:pid)"), {"pid": backend})
        while rb._control is not None and not rb._control.is_closed():
            await asyncio.sleep(0.01)
        for n in range(2, 7):  # while B is away: no notification can reach it
            a.dispatcher.bus.publish("ride.updated", {"marker": n})
        deadline = loop.time() + 15.0
        got = await _received(sub, 5, timeout_s=15.0)
        assert loop.time() < deadline
        assert got == [2, 3, 4, 5, 6]  # every one, in order, none twice
        # read back from the table on reconnecting (its LISTEN was gone when they were sent)
        assert re.search(rf"replica {rb.id}: \d+ events relayed while it was away", caplog.text)
        a.dispatcher.bus.publish("ride.updated", {"marker": 7})
        assert await _received(sub, 1, timeout_s=10.0) == [7]
        assert sub.queue.empty()
