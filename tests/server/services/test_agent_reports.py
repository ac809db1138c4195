"""What the dispatcher refuses of an agent's reports, with an error frame naming the field:
numbers beyond what it stores, poses off its floor, events out of their order's progress.

A hand-written agent (raw frames over the real link) against the real app and database.
"""

from __future__ import annotations

import json
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

from raw_link import open_link, recv, send
from server_kit import DatabaseTarget, Kit, running
from websockets.asyncio.client import ClientConnection

from protocol.agent_link import Ack, Hello, LinkError
from protocol.hospital_map import HospitalMap


@asynccontextmanager
async def raw_agent(
    kit: Kit, robot_id: str, session: str = "s1"
) -> AsyncIterator[ClientConnection]:
    """A link of ``robot_id`` past its hello and the hello's ack."""
    url = f"ws://127.0.0.1:{kit.port}/api/v1/agents/{robot_id}/link"
    ws = await open_link(url, kit.tokens[robot_id])
    try:
        await send(ws, Hello(robot_id=robot_id, agent_version="test/1", agent_session=session))
        assert isinstance(await recv(ws), Ack)
        yield ws
    finally:
        await ws.close()


def event_frame(seq: int, **fields: object) -> str:
    frame = {"type": "event", "protocol_version": "1.0", "robot_id": "tow-1",
             "agent_session": "s1", "seq": seq, "kind": "arrived", "order_id": "o-1",
             "node_id": "n1", **fields}  # fmt: skip
    return json.dumps(frame)


async def test_an_event_seq_beyond_32_bits_is_refused_naming_the_field(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit, raw_agent(kit, "tow-1") as ws:
        await ws.send(event_frame(2**31))
        error = await recv(ws)
        assert isinstance(error, LinkError)
        assert (error.field, error.reason) == (
            "event.seq",
            "Input should be less than or equal to 2147483647 (got 2147483648)",
        )
        await ws.send(event_frame(2**31 - 1))  # the largest the database stores
        ack = await recv(ws)
        assert isinstance(ack, Ack) and ack.up_to_seq == 2**31 - 1
