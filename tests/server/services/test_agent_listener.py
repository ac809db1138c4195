"""The agent listener on events: a refused order re-queues its ride, a failing order faults
the robot, an event for another order changes nothing."""

from __future__ import annotations

import logging

import pytest
from server_kit import DatabaseTarget, running
from sqlalchemy import select

from harness.scripted_robot import Script
from protocol.agent_link import Order, Point
from protocol.hospital_map import HospitalMap
from server.db.models import AuditEntry

BUSY = "busy with order 'charge-tow-1-7'; cancel it first"


@pytest.mark.e2e
async def test_an_order_the_robot_refuses_re_queues_the_ride_and_leaves_the_robot_idle(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        agent = await kit.agent("tow-1", x=12.0, y=2.0)
        take = agent.on_order
        refused: list[str] = []

        async def refuse_once(order: Order) -> None:
            if refused:
                await take(order)
                return
            refused.append(order.order_id)
            assert agent.client is not None
            await agent.client.send_event("order_failed", order_id=order.order_id, reason=BUSY)

        agent.on_order = refuse_once  # type: ignore[method-assign]
        ride = await kit.request_ride("Lobby", "Ward A")
        done = await kit.ride_until(ride["id"], "completed")
        steps = [(e["to_status"], e["reason"]) for e in done["events"]]
        assert steps[:4] == [
            ("queued", "normal ride requested"),
            ("assigned", "robot tow-1"),
            ("queued", f"re-queued: order {refused[0]} refused by the robot: {BUSY}"),
            ("assigned", "robot tow-1"),
        ]
        assert steps[-1][0] == "completed"
        async with kit.dispatcher.db.read() as session:
            robot_steps = (
                await session.scalars(
                    select(AuditEntry.to_status).where(
                        AuditEntry.entity == "robot", AuditEntry.entity_id == "tow-1"
                    )
                )
            ).all()
        assert "fault" not in robot_steps


async def test_a_failure_of_the_order_the_robot_runs_faults_it(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        agent = await kit.agent("tow-1", x=12.0, y=2.0, script=Script(hold_at=1))
        ride = await kit.request_ride("Lobby", "Ward A")
        await kit.ride_until(ride["id"], "to_pickup")
        live = kit.dispatcher.fleet.live_of("tow-1")
        assert agent.order is not None
        order_id = agent.order.order_id
        await kit.until(lambda: live.order_id == order_id)  # its states show the order
        assert agent.client is not None
        await agent.client.send_event("order_failed", order_id=order_id, reason="pads stuck")
        await kit.until(lambda: kit.robot_status("tow-1") == "fault")
        robot = (await kit.http.get("/api/v1/robots/tow-1", headers=kit.auth())).json()
        assert robot["status_reason"] == "order failed: pads stuck"
        requeued = await kit.ride_until(ride["id"], "queued")
        assert requeued["events"][-1]["reason"] == "re-queued: order failed: pads stuck"


async def test_an_event_for_another_order_leaves_the_ride_and_the_robot_as_they_are(
    database: DatabaseTarget, ward: HospitalMap, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO, logger="towfleet.dispatcher")
    async with running(database, ward, agents=("tow-1",)) as kit:
        agent = await kit.agent("tow-1", x=12.0, y=2.0, script=Script(hold_at=1))
        ride = await kit.request_ride("Lobby", "Ward A")
        await kit.ride_until(ride["id"], "to_pickup")
        assert agent.client is not None and agent.order is not None
        old = "return-tow-1-0a1b2c"  # the run home the ride's order replaced
        await agent.client.send_event("lane_lost", order_id=old, reason="no tape in view")
        await kit.until(lambda: not agent.client.unacked_events)  # on record
        robot = (await kit.http.get("/api/v1/robots/tow-1", headers=kit.auth())).json()
        assert (robot["status"], robot["ride_id"]) == ("busy", ride["id"])
        steps = [e["to_status"] for e in (await kit.ride(ride["id"]))["events"]]
        assert steps == ["queued", "assigned", "to_pickup"]
    assert (
        f"robot tow-1: lane_lost event for order {old} ignored "
        f"(its current order is {agent.order.order_id})"
    ) in [r.getMessage() for r in caplog.records]


async def test_a_blocked_robot_shows_blocked_until_it_drives_on(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        agent = await kit.agent("tow-1", x=12.0, y=2.0, script=Script(hold_at=1))
        ride = await kit.request_ride("Lobby", "Ward A")
        await kit.ride_until(ride["id"], "to_pickup")
        assert agent.order is not None and agent.client is not None
        order_id = agent.order.order_id
        await agent.client.send_event(
            "blocked",
            order_id=order_id,
            reason="blocked by an object 0.41 m ahead for 10 s",
            obstacle="object",
            blocked_for_s=10.0,
            obstacle_at=Point(x_m=11.2, y_m=2.05),
        )
        live = kit.dispatcher.fleet.live_of("tow-1")
        await kit.until(lambda: live.blocked is not None)
        robot = (await kit.http.get("/api/v1/robots/tow-1", headers=kit.auth())).json()
        assert robot["blocked"]["obstacle"] == "object"
        assert robot["blocked"]["at"] == {"x": 11.2, "y": 2.05}  # where the robot saw it
        assert robot["blocked"]["reason"] == "blocked by an object 0.41 m ahead for 10 s"
        assert robot["status"] != "fault"
        await agent.client.send_event(
            "unblocked", order_id=order_id, reason="the way is clear", blocked_for_s=21.0
        )
        await kit.until(lambda: live.blocked is None)
        robot = (await kit.http.get("/api/v1/robots/tow-1", headers=kit.auth())).json()
        assert robot["blocked"] is None
        rides = (await kit.http.get(f"/api/v1/rides/{ride['id']}", headers=kit.auth())).json()
        assert rides["status"] == "to_pickup"  # a blocked robot's ride waits, it is not failed
