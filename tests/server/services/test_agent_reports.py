"""What the dispatcher refuses of an agent's reports, with an error frame naming the field:
numbers beyond what it stores, poses off its floor, events out of their order's progress.

A hand-written agent (raw frames over the real link) against the real app and database.
"""

from __future__ import annotations

import asyncio
import contextlib
import json
import logging
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager

import pytest
from raw_link import open_link, recv, send
from server_kit import DatabaseTarget, Kit, running
from websockets.asyncio.client import ClientConnection

from harness.scripted_robot import Script
from protocol.agent_link import Ack, Heartbeat, Hello, LinkError, Pose, State
from protocol.hospital_map import HospitalMap
from server.db.models import Robot


@asynccontextmanager
async def raw_agent(
    kit: Kit, robot_id: str, session: str = "s1"
) -> AsyncIterator[ClientConnection]:
    """A link of ``robot_id`` past its hello and the hello's ack, kept alive by heartbeats."""
    url = f"ws://127.0.0.1:{kit.port}/api/v1/agents/{robot_id}/link"
    ws = await open_link(url, kit.tokens[robot_id])
    await send(ws, Hello(robot_id=robot_id, agent_version="test/1", agent_session=session))
    assert isinstance(await recv(ws), Ack)
    beating = asyncio.create_task(_heartbeats(ws))
    try:
        yield ws
    finally:
        beating.cancel()
        await ws.close()


async def _heartbeats(ws: ClientConnection) -> None:
    with contextlib.suppress(Exception):
        while True:
            await send(ws, Heartbeat())
            await asyncio.sleep(0.2)


def state(robot_id: str, x_m: float, y_m: float) -> State:
    pose = Pose(x_m=x_m, y_m=y_m, yaw_rad=0.0)
    return State(robot_id=robot_id, pose=pose, mode="idle", battery_soc=0.9)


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


async def test_a_pose_off_the_maps_floor_is_refused_naming_the_field(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit, raw_agent(kit, "tow-1") as ws:
        await send(ws, state("tow-1", 5000.0, 2.0))  # within the protocol's 10 km
        error = await recv(ws)
        assert isinstance(error, LinkError)
        assert (error.code, error.field, error.reason) == (
            "invalid_message",
            "state.pose.x_m",
            "5000 m is off the floor of map 'test-ward' (0 .. 20 m, so at most -5 .. 25 m)",
        )
        await send(ws, state("tow-1", 12.0, -6.0))
        error = await recv(ws)
        assert isinstance(error, LinkError) and error.field == "state.pose.y_m"
        robot = (await kit.http.get("/api/v1/robots/tow-1", headers=kit.auth())).json()
        assert robot["pose"] is None  # neither was taken
        await send(ws, state("tow-1", 12.0, 2.0))
        await kit.until(lambda: kit.robot_status("tow-1") == "idle")
        robot = (await kit.http.get("/api/v1/robots/tow-1", headers=kit.auth())).json()
        assert robot["pose"] == {"x": 12.0, "y": 2.0, "yaw_rad": 0.0}


@pytest.mark.slow
async def test_one_robots_absurd_pose_does_not_stop_assignment_for_the_others(
    database: DatabaseTarget, ward: HospitalMap, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO, logger="towfleet.dispatcher")
    async with running(database, ward, agents=("bad", "good")) as kit:
        async with kit.dispatcher.db.write() as session:  # stored before the link bounded poses
            session.add(Robot(id="bad", name="bad", status="offline", battery_soc=0.9,
                              pose_x_m=1e308, pose_y_m=2.0, pose_yaw_rad=0.0))  # fmt: skip
        async with raw_agent(kit, "bad"):  # connected and idle, no state yet: the stored pose
            await kit.until(lambda: kit.robot_status("bad") == "idle")
            await kit.agent("good", x=14.0, y=2.0, script=Script(hold_at=1))
            first = await kit.request_ride("Lobby", "Ward A")
            second = await kit.request_ride("Lobby", "Radiology")
            taken = await kit.ride_until(first["id"], "to_pickup")
            assert taken["robot_id"] == "good"
            await kit.refresh()
            assert kit.robot_status("bad") == "idle"
            assert (await kit.ride(second["id"]))["status"] == "queued"
    skipped = [
        r for r in caplog.records if r.getMessage() == "robot bad left out of this assignment pass"
    ]
    assert skipped and skipped[0].exc_info is not None
    assert skipped[0].exc_info[0] is OverflowError
    assert not [r for r in caplog.records if "dispatcher pass failed" in r.getMessage()]
