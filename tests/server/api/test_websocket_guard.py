"""Which WebSockets open: browsers only from allowed origins, and within the caps."""

from __future__ import annotations

import asyncio
import contextlib
import json
from contextlib import AsyncExitStack

import pytest
from server_kit import DatabaseTarget, running
from websockets.asyncio.client import ClientConnection, connect
from websockets.exceptions import InvalidStatus
from websockets.typing import Origin

from protocol.hospital_map import HospitalMap

DASHBOARD = "https://dash.hospital.example"


async def _refusal(url: str, origin: str | None = None) -> tuple[int, dict[str, str], str]:
    """(status, headers, message) of a refused handshake."""
    with pytest.raises(InvalidStatus) as refused:
        async with connect(url, origin=Origin(origin) if origin else None, proxy=None):
            pass
    response = refused.value.response
    headers = {k.lower(): v for k, v in response.headers.raw_items()}
    return response.status_code, headers, json.loads(response.body)["message"]


async def _opens(url: str, origin: str | None = None) -> bool:
    async with connect(url, origin=Origin(origin) if origin else None, proxy=None) as ws:
        await ws.send("ping")  # the stream ignores client frames
        return True


async def test_the_event_stream_admits_its_own_and_the_cors_origins_only(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",), cors_origins=[DASHBOARD]) as kit:
        events = f"ws://127.0.0.1:{kit.port}/api/v1/events?token={kit.tokens['staff']}"
        status, _, message = await _refusal(events, "https://evil.example")
        assert status == 403
        assert message == (
            "origin 'https://evil.example' may not open this WebSocket; "
            f"allowed: same host, {DASHBOARD}"
        )
        assert (await _refusal(events, "null"))[0] == 403
        assert await _opens(events, DASHBOARD)
        assert await _opens(events, f"http://127.0.0.1:{kit.port}")  # same origin
        assert await _opens(events)  # no Origin: not a browser
        link = f"ws://127.0.0.1:{kit.port}/api/v1/agents/tow-1/link?token={kit.tokens['tow-1']}"
        assert (await _refusal(link, "https://evil.example"))[0] == 403
        await kit.agent("tow-1", x=6.0, y=2.0)  # an agent sends no Origin and is admitted


async def test_websockets_beyond_the_caps_are_refused_until_one_closes(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    caps = {"ws_max_per_credential": 2, "ws_max_connections": 3}
    async with running(database, ward, **caps) as kit:
        base = f"ws://127.0.0.1:{kit.port}/api/v1/events?token="
        staff, admin = base + kit.tokens["staff"], base + kit.tokens["admin"]
        async with AsyncExitStack() as stack:
            held: list[ClientConnection] = [
                await stack.enter_async_context(connect(staff, proxy=None)) for _ in range(2)
            ]
            status, headers, message = await _refusal(staff)
            assert (status, headers["retry-after"]) == (429, "5")
            assert message == (
                "this credential has its maximum of 2 WebSockets open; close one first"
            )
            held.append(await stack.enter_async_context(connect(admin, proxy=None)))
            status, headers, message = await _refusal(admin)
            assert (status, headers["retry-after"]) == (503, "5")
            assert message == "the dispatcher has its maximum of 3 WebSockets open"
            await held[0].close()
            for _ in range(100):  # until the server has seen it close, 2 s at most
                with contextlib.suppress(InvalidStatus):
                    if await _opens(staff):
                        break
                await asyncio.sleep(0.02)
            else:
                raise AssertionError("a closed WebSocket still counts against the caps")
