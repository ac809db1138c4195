"""A hand-written agent: raw WebSocket frames to the dispatcher's link, for wire-level tests."""

from __future__ import annotations

import asyncio

import pytest
from pydantic import BaseModel
from websockets.asyncio.client import ClientConnection, connect
from websockets.exceptions import ConnectionClosed

from protocol.agent_link import Message, encode_message, parse_message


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
    """The close code and reason the dispatcher sends, skipping any frames before it."""
    with pytest.raises(ConnectionClosed) as closed:
        while True:
            await asyncio.wait_for(ws.recv(), timeout_s)
    assert closed.value.rcvd is not None
    return closed.value.rcvd.code, closed.value.rcvd.reason
