"""A hand-written agent: raw WebSocket frames to the dispatcher's link, for wire-level tests."""

from __future__ import annotations

import asyncio
import contextlib
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import pytest
from pydantic import BaseModel
from websockets.asyncio.client import ClientConnection, connect
from websockets.exceptions import ConnectionClosed

from protocol.agent_link import Ack, Heartbeat, Hello, Message, encode_message, parse_message


async def open_link(url: str, token: str | None) -> ClientConnection:
    """A raw WebSocket to ``url``, the token in the Authorization header."""
    headers = {"Authorization": f"Bearer {token}"} if token else {}
    return await connect(url, additional_headers=headers, proxy=None)


async def send(ws: ClientConnection, message: BaseModel) -> None:
    await ws.send(encode_message(message))


async def recv(
    ws: ClientConnection, *, skip_heartbeats: bool = True, timeout_s: float = 3.0
) -> Message:
    """The next message from the dispatcher within ``timeout_s``; its heartbeats, which
    may come at any moment (even between a hello and its ack), are skipped unless asked
    for, and do not extend the wait."""
    async with asyncio.timeout(timeout_s):
        while True:
            message = parse_message(await ws.recv())
            if not (skip_heartbeats and message.type == "heartbeat"):
                return message


async def close_code(ws: ClientConnection, timeout_s: float = 3.0) -> tuple[int, str]:
    """The close code and reason the dispatcher sends within ``timeout_s``, skipping any
    frames before it (heartbeats do not extend the wait)."""
    with pytest.raises(ConnectionClosed) as closed:
        async with asyncio.timeout(timeout_s):
            while True:
                await ws.recv()
    assert closed.value.rcvd is not None
    return closed.value.rcvd.code, closed.value.rcvd.reason


@asynccontextmanager
async def raw_agent(
    base_url: str, robot_id: str, token: str, *, session: str = "s1"
) -> AsyncIterator[ClientConnection]:
    """``robot_id``'s link past its hello and the hello's ack, kept alive by heartbeats."""
    ws = await open_link(f"{base_url}/api/v1/agents/{robot_id}/link", token)
    await send(ws, Hello(robot_id=robot_id, agent_version="test/1", agent_session=session))
    assert isinstance(await recv(ws), Ack)
    beating = asyncio.create_task(_heartbeats(ws))
    try:
        yield ws
    finally:
        beating.cancel()
        await ws.close()


async def _heartbeats(ws: ClientConnection) -> None:
    with contextlib.suppress(Exception):  # the link closed: nothing left to keep alive
        while True:
            await send(ws, Heartbeat())
            await asyncio.sleep(0.2)
