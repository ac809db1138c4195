"""A docking that waits for staff, on the dispatcher's side: the robot's ``dock_blocked``
report in the ride's audit log, API view and event stream, and staff's retry.

A hand-written agent (raw frames over the real link) against the real app and database.
"""

from __future__ import annotations

import asyncio
import json
from typing import Any

from raw_link import recv, send
from server_kit import DatabaseTarget, Kit, running
from test_agent_reports import event, node_with, state, take_ride
from websockets.asyncio.client import ClientConnection, connect

from protocol.agent_link import ErrorEntry, InstantAction, Order
from protocol.hospital_map import HospitalMap

BLOCKED = (
    "chair out of reach: its casters stand 29.6 cm to the patient's left and 1.2 cm behind "
    "the floor marks, the chair turned 0.8 deg to its left (the robot docks a chair within "
    "20 cm to either side, 30 cm ahead or behind and 12 deg of the floor marks); move it onto "
    "the marks, then retry docking"
)


async def docking(kit: Kit, ws: ClientConnection) -> tuple[dict[str, Any], Order]:
    """tow-1 drove its ride's order to the pickup: the ride is docking."""
    ride, order = await take_ride(kit, ws)
    ack = await event(ws, 1, "arrived", node_id=node_with(order, "dock"), station="Lobby",
                      order_id=order.order_id)  # fmt: skip
    assert ack.type == "ack"
    await kit.ride_until(ride["id"], "docking")
    return ride, order


async def blocked_becomes(kit: Kit, ride_id: str, wanted: str | None) -> dict[str, Any]:
    """The ride once its ``docking_blocked`` is ``wanted`` (within 5 s)."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + 5.0
    while True:
        ride = await kit.ride(ride_id)
        if ride["docking_blocked"] == wanted or loop.time() > deadline:
            assert ride["docking_blocked"] == wanted, ride
            return ride
        await asyncio.sleep(0.02)


async def retry(kit: Kit, ride_id: str) -> tuple[int, dict[str, Any]]:
    r = await kit.http.post(f"/api/v1/rides/{ride_id}/retry-docking", headers=kit.auth())
    return r.status_code, r.json()


async def test_a_blocked_docking_is_on_record_and_staff_retry_reaches_the_robot(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit, kit.raw_agent("tow-1") as ws:
        ride, order = await docking(kit, ws)
        events_url = f"{kit.ws_url}/api/v1/events?types=ride.updated&token={kit.tokens['staff']}"
        async with connect(events_url, proxy=None) as stream:
            ack = await event(ws, 2, "dock_blocked", node_id=node_with(order, "dock"),
                              station="Lobby", reason=BLOCKED, order_id=order.order_id)  # fmt: skip
            assert ack.type == "ack"
            update = json.loads(await stream.recv())
        assert update["type"] == "ride.updated"
        assert update["data"]["id"] == ride["id"] and update["data"]["docking_blocked"] == BLOCKED
        detail = await kit.ride(ride["id"])
        assert detail["status"] == "docking" and detail["docking_blocked"] == BLOCKED
        last = detail["events"][-1]
        assert (last["from_status"], last["to_status"], last["actor"]) == (
            "docking", "docking", "robot:tow-1"
        )  # fmt: skip
        assert last["reason"] == f"docking waits for staff at Lobby: {BLOCKED}"
        listed = (await kit.http.get("/api/v1/rides", headers=kit.auth())).json()["items"]
        assert listed[0]["docking_blocked"] == BLOCKED

        code, body = await retry(kit, ride["id"])
        assert code == 200 and body["status"] == "docking" and body["docking_blocked"] is None
        action = await recv(ws)
        assert isinstance(action, InstantAction)
        assert (action.action_type, action.order_id) == ("retry_docking", order.order_id)
        detail = await kit.ride(ride["id"])
        assert detail["docking_blocked"] is None
        last = detail["events"][-1]
        assert last["actor"].startswith("token:") and last["to_status"] == "docking"
        assert last["reason"] == "retry docking at Lobby: staff moved the chair (robot tow-1)"

        code, body = await retry(kit, ride["id"])  # nothing waits any more
        assert code == 409
        assert body["message"] == (
            f"ride {ride['id']} is docking and robot tow-1 has not reported its chair out "
            "of reach: there is nothing to retry"
        )


async def test_retry_docking_is_refused_naming_the_ride_and_its_state(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit, kit.raw_agent("tow-1") as ws:
        code, body = await retry(kit, "999")
        assert (code, body["message"]) == (404, "ride 999 not found")
        ride, _order = await take_ride(kit, ws)
        code, body = await retry(kit, ride["id"])
        assert code == 409
        assert body["message"] == (
            f"ride {ride['id']} is to_pickup: only a ride whose docking waits for staff "
            "can retry docking"
        )


async def test_the_robots_states_keep_the_wait_known(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    """A dispatcher that missed the event (restarted during the wait) learns it from the
    robot's warning; once the states drop the warning the ride no longer waits."""
    async with running(database, ward, agents=("tow-1",)) as kit, kit.raw_agent("tow-1") as ws:
        ride, order = await docking(kit, ws)
        waiting = state("tow-1", 12.0, 2.0).model_copy(
            update={
                "order_id": order.order_id,
                "order_status": "executing",
                "last_node_index": 1,
                "last_node_id": node_with(order, "dock"),
                "mode": "docking",
                "errors": [ErrorEntry(code="chair_out_of_reach", level="warning",
                                      message=BLOCKED)],
            }
        )  # fmt: skip
        await send(ws, waiting)
        assert (await blocked_becomes(kit, ride["id"], BLOCKED))["status"] == "docking"
        await send(ws, waiting.model_copy(update={"errors": []}))
        assert (await blocked_becomes(kit, ride["id"], None))["status"] == "docking"
        code, _body = await retry(kit, ride["id"])
        assert code == 409
