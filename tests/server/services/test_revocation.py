"""Revoking a token closes its open WebSockets within the token cache TTL: agent links with
4410, event streams with 4401; the sockets of other tokens stay open."""

from __future__ import annotations

import asyncio
import json

import pytest
from manual_clock import ManualClock
from raw_link import close_code, open_link, recv, send
from server_kit import DatabaseTarget, Kit, running
from websockets.asyncio.client import ClientConnection, connect

from protocol.agent_link import Ack, Event
from protocol.hospital_map import HospitalMap
from server.security import revoke_token
from server.services.revocation import RevocationSweep


async def revoke(kit: Kit, *names: str) -> None:
    """``towfleet tokens revoke`` of these tokens (``tft_<id>_<secret>``), as another process."""
    async with kit.dispatcher.db.write() as session:
        for name in names:
            assert await revoke_token(session, kit.tokens[name].split("_")[1])


async def event_stream(kit: Kit, role: str) -> ClientConnection:
    return await connect(f"{kit.ws_url}/api/v1/events?token={kit.tokens[role]}", proxy=None)


async def robot_update(ws: ClientConnection, robot_id: str, status: str) -> None:
    """Read the stream until it shows ``robot_id`` with ``status`` (3 s at most)."""
    async with asyncio.timeout(3.0):
        while True:
            event = json.loads(await ws.recv())
            data = event["data"]
            if event["type"] == "robot.updated" and (data["id"], data["status"]) == (
                robot_id,
                status,
            ):
                return


@pytest.mark.slow
async def test_revoking_a_token_closes_its_agent_link_4410_and_its_event_stream_4401(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1", "tow-2"), token_cache_ttl_s=0.5) as kit:
        async with kit.raw_agent("tow-1") as gone, kit.raw_agent("tow-2") as kept:
            staff, admin = await event_stream(kit, "staff"), await event_stream(kit, "admin")
            await kit.until(lambda: kit.dispatcher.bus.subscriber_count == 2)
            await revoke(kit, "tow-1", "staff")
            assert await close_code(gone, timeout_s=5.0) == (4410, "token revoked")
            assert await close_code(staff, timeout_s=5.0) == (4401, "token revoked")
            await robot_update(admin, "tow-1", "offline")  # the admin's stream lives on
            event = Event(robot_id="tow-2", agent_session="s1", seq=1, kind="arrived",
                          order_id="o-1", node_id="n1")  # fmt: skip
            await send(kept, event)
            assert isinstance(await recv(kept), Ack)
            await admin.close()
        again = await open_link(f"{kit.ws_url}/api/v1/agents/tow-1/link", kit.tokens["tow-1"])
        assert await close_code(again) == (4401, "a valid bearer token is required")


async def test_a_revoked_link_is_closed_at_the_next_token_cache_interval(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",), token_cache_ttl_s=3600) as kit:
        d, clock = kit.dispatcher, ManualClock()
        sweep = RevocationSweep(db=d.db, hub=d.hub, bus=d.bus, interval_s=10.0, clock=clock)
        task = asyncio.create_task(sweep.run())
        try:
            async with kit.raw_agent("tow-1") as ws:
                await kit.until(lambda: clock.deadlines() == {10.0})
                await clock.advance(0.5)
                await revoke(kit, "tow-1")  # at 0.5 s
                await clock.advance(9.49)
                assert d.hub.is_connected("tow-1")
                await clock.advance(0.01)  # 10 s: the sweep after the revocation
                assert await close_code(ws) == (4410, "token revoked")
                await kit.until(lambda: clock.deadlines() == {20.0})  # and the next is armed
        finally:
            task.cancel()
