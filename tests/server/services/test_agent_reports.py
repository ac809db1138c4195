"""What the dispatcher refuses of an agent's reports, with an error frame naming the field:
numbers beyond what it stores, poses off its floor, events out of their order's progress.

A hand-written agent (raw frames over the real link) against the real app and database.
"""

from __future__ import annotations

import json
import logging
from typing import Any

import pytest
from raw_link import recv, send
from server_kit import DatabaseTarget, Kit, running
from websockets.asyncio.client import ClientConnection

from harness.scripted_robot import Script
from protocol.agent_link import Ack, Event, LinkError, Order, Pose, State
from protocol.hospital_map import HospitalMap
from server.db.models import Robot


def state(robot_id: str, x_m: float, y_m: float) -> State:
    pose = Pose(x_m=x_m, y_m=y_m, yaw_rad=0.0)
    return State(robot_id=robot_id, pose=pose, mode="idle", battery_soc=0.9)


async def take_ride(kit: Kit, ws: ClientConnection) -> tuple[dict[str, Any], Order]:
    """tow-1 (the raw agent) is given a ride and reports driving its order: to_pickup."""
    await send(ws, state("tow-1", 12.0, 2.0))
    await kit.until(lambda: kit.robot_status("tow-1") == "idle")
    ride = await kit.request_ride("Lobby", "Ward A")
    order = await recv(ws, timeout_s=5.0)
    assert isinstance(order, Order)
    driving = state("tow-1", 12.0, 2.0).model_copy(
        update={
            "order_id": order.order_id,
            "order_status": "executing",
            "last_node_index": 0,
            "last_node_id": order.nodes[0].node_id,
            "mode": "standalone",
        }
    )
    await send(ws, driving)
    await kit.ride_until(ride["id"], "to_pickup")
    return ride, order


def node_with(order: Order, action: str) -> str:
    return next(n.node_id for n in order.nodes if any(a.action_type == action for a in n.actions))


async def event(ws: ClientConnection, seq: int, kind: str, **fields: object) -> Ack | LinkError:
    """Send event ``seq`` of tow-1's session s1; the dispatcher's answer."""
    await send(ws, Event.model_validate({"robot_id": "tow-1", "agent_session": "s1", "seq": seq,
                                         "kind": kind, **fields}))  # fmt: skip
    answer = await recv(ws)
    assert isinstance(answer, Ack | LinkError), answer
    return answer


def event_frame(seq: int, **fields: object) -> str:
    frame = {"type": "event", "protocol_version": "1.0", "robot_id": "tow-1",
             "agent_session": "s1", "seq": seq, "kind": "arrived", "order_id": "o-1",
             "node_id": "n1", **fields}  # fmt: skip
    return json.dumps(frame)


async def test_an_event_seq_beyond_32_bits_is_refused_naming_the_field(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit, kit.raw_agent("tow-1") as ws:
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
    async with running(database, ward, agents=("tow-1",)) as kit, kit.raw_agent("tow-1") as ws:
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
        async with kit.raw_agent("bad"):  # connected and idle, no state yet: the stored pose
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


async def test_an_event_that_would_move_a_ride_must_name_its_order(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit, kit.raw_agent("tow-1") as ws:
        ride, _ = await take_ride(kit, ws)
        error = await event(ws, 1, "completed", order_id=None)
        assert isinstance(error, LinkError)
        assert (error.code, error.field, error.reason) == (
            "invalid_message",
            "event.order_id",
            "a completed event must name its order",
        )
        steps = [e["to_status"] for e in (await kit.ride(ride["id"]))["events"]]
        assert steps == ["queued", "assigned", "to_pickup"]


async def test_events_must_follow_their_orders_progress(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit, kit.raw_agent("tow-1") as ws:
        ride, order = await take_ride(kit, ws)
        mine = {"order_id": order.order_id}
        pickup, destination = node_with(order, "dock"), node_with(order, "undock")
        refused = [
            await event(ws, 1, "completed", **mine),
            await event(ws, 2, "docked", node_id=pickup, **mine),
            await event(ws, 3, "arrived", node_id=destination, **mine),
        ]
        assert [e.type for e in refused] == ["error"] * 3
        assert [(e.field, e.reason) for e in refused if isinstance(e, LinkError)] == [
            (
                "event.kind",
                f"a {kind} event for order {order.order_id}, but ride {ride['id']} "
                f"is to_pickup: it must be {needed} first",
            )
            for kind, needed in (
                ("completed", "towing"),
                ("docked", "docking"),
                ("arrived", "towing"),
            )
        ]
        steps = [e["to_status"] for e in (await kit.ride(ride["id"]))["events"]]
        assert steps == ["queued", "assigned", "to_pickup"]  # nothing that never happened
        answers = [
            await event(ws, 4, "arrived", node_id=pickup, station="Lobby", **mine),
            await event(ws, 5, "docked", node_id=pickup, **mine),
            await event(ws, 6, "arrived", node_id=destination, station="Ward A", **mine),
            await event(ws, 7, "completed", **mine),
        ]
        assert [(a.type, getattr(a, "up_to_seq", None)) for a in answers] == [
            ("ack", 4), ("ack", 5), ("ack", 6), ("ack", 7)
        ]  # fmt: skip
        done = await kit.ride_until(ride["id"], "completed")
        assert [e["to_status"] for e in done["events"]] == [
            "queued", "assigned", "to_pickup", "docking", "towing", "undocking", "completed"
        ]  # fmt: skip
