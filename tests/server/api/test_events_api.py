"""WS /api/v1/events: numbered envelopes of ride and robot changes, replay with since."""

from __future__ import annotations

import asyncio
import json
from datetime import datetime

import pytest
from server_kit import DatabaseTarget, running
from websockets.asyncio.client import connect
from websockets.exceptions import InvalidStatus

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


async def test_a_since_beyond_what_an_event_number_holds_gets_422_naming_it(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward) as kit:
        url = f"ws://127.0.0.1:{kit.port}/api/v1/events?token={kit.tokens['staff']}"
        cases = {
            "9" * 5000: "since: Unable to parse input string as an integer, exceeded maximum size",
            str(2**63): "since: Input should be less than or equal to 9223372036854775807",
            "-1": "since: Input should be greater than or equal to 0",
            "soon": "since: Input should be a valid integer, unable to parse string as an integer",
        }
        for since, message in cases.items():
            with pytest.raises(InvalidStatus) as refused:
                async with connect(f"{url}&since={since}", proxy=None):
                    pass
            assert refused.value.response.status_code == 422
            body = json.loads(refused.value.response.body)
            assert body["message"] == message
            assert body["detail"][0]["loc"] == ["query", "since"]
        async with connect(f"{url}&since={2**63 - 1}", proxy=None) as ws:
            await ws.send("still open")
