"""WS /api/v1/events: numbered envelopes of ride and robot changes, replay with since."""

from __future__ import annotations

import asyncio
import json
from datetime import datetime

from server_kit import DatabaseTarget, running
from websockets.asyncio.client import connect

from protocol.hospital_map import HospitalMap


async def _next(ws, kind: str) -> dict:  # type: ignore[no-untyped-def]
    while True:
        event = json.loads(await asyncio.wait_for(ws.recv(), 5.0))
        if event["type"] == kind:
            return event  # type: ignore[no-any-return]


async def test_the_stream_carries_ride_robot_and_telemetry_events(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        url = f"ws://127.0.0.1:{kit.port}/api/v1/events?token={kit.tokens['staff']}"
        async with connect(url, proxy=None) as ws:
            ride = await kit.request_ride("Lobby", "Ward A")
            created = await _next(ws, "ride.updated")
            assert created["data"]["id"] == ride["id"] and created["data"]["status"] == "queued"
            assert isinstance(created["seq"], int)
            datetime.fromisoformat(created["at"])
            await kit.agent("tow-1", x=6.0, y=2.0)
            robot = await _next(ws, "robot.updated")
            assert robot["data"]["id"] == "tow-1"
            telemetry = await _next(ws, "robot.telemetry")
            assert telemetry["data"]["robot_id"] == "tow-1"
            assert set(telemetry["data"]["pose"]) == {"x", "y", "yaw_rad"}
            seqs = [created["seq"], robot["seq"], telemetry["seq"]]
            assert seqs == sorted(seqs)
        replay = f"{url}&since={created['seq'] - 1}&types=ride.updated"
        async with connect(replay, proxy=None) as ws:
            again = json.loads(await asyncio.wait_for(ws.recv(), 5.0))
            assert (again["seq"], again["data"]["id"]) == (created["seq"], ride["id"])
