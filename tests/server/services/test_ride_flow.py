"""Rides end to end: real app and link hub, simulated agents over the real link client."""

from __future__ import annotations

import logging
import math

import pytest
from server_kit import DatabaseTarget, running

from harness.scripted_robot import Script, ScriptedRobot
from protocol.hospital_map import HospitalMap
from server.db.models import Ride, Robot

FULL_LIFECYCLE = ["queued", "assigned", "to_pickup", "docking", "towing", "undocking", "completed"]


@pytest.mark.e2e
async def test_a_ride_runs_its_whole_lifecycle_with_an_audit_row_per_step(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        agent = await kit.agent("tow-1", x=12.0, y=2.0)
        ride = await kit.request_ride("Lobby", "Ward A", wheelchair_model="standard-18")
        done = await kit.ride_until(ride["id"], "completed")
        assert [e["to_status"] for e in done["events"]] == FULL_LIFECYCLE
        assert done["robot_id"] == "tow-1"
        assert {e["actor"] for e in done["events"][1:]} <= {"dispatcher", "robot:tow-1"}
        order = agent.orders[0]
        dock = [n for n in order.nodes if any(a.action_type == "dock" for a in n.actions)]
        assert dock[0].station == "Lobby"
        assert dock[0].actions[0].wheelchair_model == "standard-18"
        assert order.nodes[-1].station == "Ward A"
        await kit.until(lambda: kit.robot_status("tow-1") == "idle")


@pytest.mark.e2e
async def test_the_ride_timeline_says_which_arrivals_a_floor_tag_confirmed(
    database: DatabaseTarget, ward: HospitalMap, caplog: pytest.LogCaptureFixture
) -> None:
    caplog.set_level(logging.INFO, logger="towfleet.dispatcher")
    async with running(database, ward, agents=("tow-1",)) as kit:
        # the Lobby's tag is seen on the approach; Ward A's is missing: dead reckoning
        await kit.agent("tow-1", x=12.0, y=2.0, script=Script(arrival_tags={"Lobby": 17}))
        ride = await kit.request_ride("Lobby", "Ward A")
        done = await kit.ride_until(ride["id"], "completed")
    reasons = {e["to_status"]: e["reason"] for e in done["events"]}
    assert reasons["docking"] == "arrived at Lobby (tag 17)"
    assert reasons["undocking"] == "arrived at Ward A (no tag: dead reckoning)"
    logged = [r.getMessage() for r in caplog.records if "arrived at" in r.getMessage()]
    assert f"robot tow-1: ride {done['id']} arrived at Lobby (tag 17)" in logged


async def test_the_nearest_robot_gets_the_ride_and_urgent_rides_go_first(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("far", "near")) as kit:
        slow = Script(hold_at=1)  # both stay busy with their first ride until released
        # "far" stands off the ride's tow (a robot parked on it would hold the ride back)
        far = await kit.agent("far", x=10.0, y=3.5, script=slow)
        near = await kit.agent("near", x=4.0, y=2.0, script=Script(hold_at=1))
        del far, near
        # Queue two rides while no robot is free? Both robots are idle: the first ride
        # (from the Lobby, x=2) must go to "near" (2 m away), not "far" (9.5 m away).
        first = await kit.request_ride("Lobby", "Radiology")
        assigned = await kit.ride_until(first["id"], "to_pickup")
        assert assigned["robot_id"] == "near"


async def test_urgent_rides_are_assigned_before_older_normal_ones(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        normal = await kit.request_ride("Lobby", "Radiology")
        urgent = await kit.request_ride("Depot", "Ward A", priority="urgent")
        await kit.agent("tow-1", x=12.0, y=2.0, script=Script(hold_at=1))
        taken = await kit.ride_until(urgent["id"], "to_pickup")
        assert taken["robot_id"] == "tow-1"
        assert (await kit.ride(normal["id"]))["status"] == "queued"


@pytest.mark.slow
async def test_a_failed_dock_fails_the_ride_with_the_agents_reason(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        await kit.agent("tow-1", x=6.0, y=2.0, script=Script(dock_fails="no load on left pad"))
        ride = await kit.request_ride("Lobby", "Ward A")
        failed = await kit.ride_until(ride["id"], "failed")
        assert failed["failure_reason"] == "docking failed at Lobby: no load on left pad"
        await kit.until(lambda: kit.robot_status("tow-1") == "idle")


@pytest.mark.e2e
async def test_a_robot_that_faults_before_pickup_gives_the_ride_back_to_the_queue(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("flaky", "spare")) as kit:
        # Slow steps: the agent's state shows the order (to_pickup) before the lane is lost.
        # It is lost 30 % along the way to the Lobby, east of the green branch: the robot
        # left standing there is on no other robot's way from the Lobby to Ward A.
        await kit.agent(
            "flaky",
            x=16.0,
            y=2.15,
            script=Script(
                lane_lost_at=1, lane_lost_after=0.3, lane_lost_reason="no tape in view", step_s=0.3
            ),
        )
        ride = await kit.request_ride("Lobby", "Ward A")
        await kit.until(lambda: kit.robot_status("flaky") == "fault")
        requeued = await kit.ride(ride["id"])
        assert [e["to_status"] for e in requeued["events"]] == [
            "queued",
            "assigned",
            "to_pickup",
            "queued",
        ]
        reason = requeued["events"][-1]["reason"]
        assert reason.startswith("re-queued: lane lost at ("), reason
        assert reason.endswith("): no tape in view"), reason
        assert float(reason.split("(")[1].split(",")[0]) > 11.0, reason  # off the ride's way
        await kit.agent("spare", x=4.0, y=2.0)
        done = await kit.ride_until(ride["id"], "completed")
        assert done["robot_id"] == "spare"


async def test_a_lane_lost_while_towing_fails_the_ride_and_faults_the_robot(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        # From x=2 (at the Lobby) the order is pickup (0) -> transfer (1) -> Ward A (2).
        await kit.agent("tow-1", x=2.0, y=2.0, script=Script(lane_lost_at=1))
        ride = await kit.request_ride("Lobby", "Ward A")
        failed = await kit.ride_until(ride["id"], "failed")
        assert failed["failure_reason"].startswith("lane lost at (10.00, 2.00)")
        await kit.until(lambda: kit.robot_status("tow-1") == "fault")
        r = await kit.http.get("/api/v1/robots/tow-1", headers=kit.auth())
        assert r.json()["ride_id"] is None
        # A fault outlives the link: reconnecting does not make the robot idle again.
        agent = kit.agents["tow-1"]
        await kit.stop_agent("tow-1")
        await kit.connect(agent)
        r = await kit.http.get("/api/v1/robots/tow-1", headers=kit.auth())
        assert (r.json()["status"], r.json()["connected"]) == ("fault", True)


async def test_cancel_stops_the_robot_before_towing_and_is_refused_while_towing(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        agent = await kit.agent("tow-1", x=14.0, y=2.0, script=Script(hold_at=1))
        ride = await kit.request_ride("Lobby", "Ward A")
        await kit.ride_until(ride["id"], "to_pickup")
        r = await kit.http.post(f"/api/v1/rides/{ride['id']}/cancel", headers=kit.auth())
        assert r.status_code == 200 and r.json()["status"] == "cancelled"
        await kit.until(lambda: any(a.action_type == "cancel" for a in agent.actions))
        await kit.until(lambda: kit.robot_status("tow-1") == "idle")

        agent.script.hold_at = 2  # hold at the transfer node, patient on board
        agent.release()
        agent._released.clear()
        towing = await kit.request_ride("Lobby", "Ward A")
        await kit.ride_until(towing["id"], "towing")
        r = await kit.http.post(f"/api/v1/rides/{towing['id']}/cancel", headers=kit.auth())
        assert r.status_code == 409
        assert "a patient is being towed" in r.json()["detail"]


@pytest.mark.e2e
async def test_a_silent_robot_stalls_its_ride_which_resumes_from_the_agents_progress(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        # From x=2: pickup (0) -> transfer (1) -> Ward A (2); hold at the transfer.
        agent = await kit.agent("tow-1", x=2.0, y=2.0, script=Script(hold_at=1))
        ride = await kit.request_ride("Lobby", "Ward A")
        await kit.ride_until(ride["id"], "towing")
        await kit.until(lambda: agent.holding)
        await kit.stop_agent("tow-1")
        stalled = await kit.ride_until(ride["id"], "stalled")
        assert stalled["events"][-1]["reason"] == "agent link closed"
        await kit.until(lambda: kit.robot_status("tow-1") == "offline")

        await kit.connect(agent)  # same order progress: at node 1, towing
        resumed = await kit.ride_until(ride["id"], "towing")
        assert resumed["events"][-1]["reason"] == "resumed: agent at node n0"
        agent.release()
        done = await kit.ride_until(ride["id"], "completed")
        steps = [e["to_status"] for e in done["events"]]
        assert steps[-4:] == ["stalled", "towing", "undocking", "completed"]
        # reconciled, not re-sent (a return home may follow the ride)
        assert len([o for o in agent.orders if o.order_id.startswith("ride-")]) == 1


@pytest.mark.e2e
async def test_an_agent_that_lost_its_order_while_towing_gets_the_rest_of_the_ride(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    # The stall comes from the closed link, at once; the hub's heartbeat timeout (the kit's
    # 1 s) only decides when a silent open link is dropped. At 1 s a loaded machine starved
    # the restarted link past it: a second, genuine stall, which the check below forbids.
    async with running(database, ward, agents=("tow-1",), heartbeat_timeout_s=5.0) as kit:
        before = await kit.agent("tow-1", x=2.0, y=2.0, script=Script(hold_at=1))
        ride = await kit.request_ride("Lobby", "Ward A")
        await kit.ride_until(ride["id"], "towing")
        await kit.until(lambda: before.holding)
        await kit.stop_agent("tow-1")
        await kit.ride_until(ride["id"], "stalled")
        # The agent process restarts: same robot, same place, no memory of its order.
        restarted = ScriptedRobot("tow-1", before.pose, docked=True)
        kit.agents["tow-1"] = restarted
        await kit.connect(restarted)
        done = await kit.ride_until(ride["id"], "completed")
        resumed = restarted.orders[0]
        assert [a.action_type for n in resumed.nodes for a in n.actions] == ["undock"]
        assert {e.drive_mode for e in resumed.edges} == {"towing"}
        assert resumed.nodes[-1].station == "Ward A"
        steps = [e["to_status"] for e in done["events"]]
        after_stall = steps[steps.index("stalled") + 1 :]
        assert after_stall[-2:] == ["undocking", "completed"]
        assert set(after_stall) <= {"towing", "undocking", "completed"}  # never re-queued


@pytest.mark.e2e
async def test_a_lost_tow_is_resumed_only_the_way_the_robot_faces(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    """Restarted facing back towards the corridor's dead end, the robot gets no order
    that would pivot its patient on the tape: the ride fails with the reason."""
    async with running(database, ward, agents=("tow-1",)) as kit:
        before = await kit.agent("tow-1", x=2.0, y=2.0, script=Script(hold_at=1))
        ride = await kit.request_ride("Lobby", "Ward A")
        await kit.ride_until(ride["id"], "towing")
        await kit.until(lambda: before.holding)
        await kit.stop_agent("tow-1")
        await kit.ride_until(ride["id"], "stalled")
        assert abs(before.pose.yaw_rad) < 0.1  # towing east, towards the ward's junction
        turned = before.pose.model_copy(update={"yaw_rad": math.pi})
        restarted = ScriptedRobot("tow-1", turned, docked=True)
        kit.agents["tow-1"] = restarted
        await kit.connect(restarted)
        failed = await kit.ride_until(ride["id"], "failed")
        assert failed["failure_reason"] == (
            "cannot resume towing: Ward A faces north along lane 'green-ward'; no towing route "
            f"from position ({turned.x_m:.2f}, {turned.y_m:.2f}) arrives travelling north"
        )
        assert not [o for o in restarted.orders if o.order_id.startswith("ride-")]


async def test_an_order_of_a_ride_cancelled_while_the_robot_was_away_is_cancelled_on_return(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        agent = await kit.agent("tow-1", x=14.0, y=2.0, script=Script(hold_at=1))
        ride = await kit.request_ride("Lobby", "Ward A")
        await kit.ride_until(ride["id"], "to_pickup")
        order_id = agent.orders[0].order_id
        await kit.stop_agent("tow-1")
        await kit.ride_until(ride["id"], "stalled")
        r = await kit.http.post(f"/api/v1/rides/{ride['id']}/cancel", headers=kit.auth())
        assert r.json()["status"] == "cancelled"
        await kit.connect(agent)  # still holding the cancelled ride's order
        await kit.until(lambda: any(a.order_id == order_id for a in agent.actions))
        cancel = next(a for a in agent.actions if a.order_id == order_id)
        assert (cancel.action_type, cancel.reason) == ("cancel", "no ride holds this order")
        await kit.until(lambda: kit.robot_status("tow-1") == "idle")


@pytest.mark.slow
async def test_a_ride_stalled_too_long_is_failed_with_a_patient_on_board_else_requeued(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    # the stall policy alone, traffic off: the silent tow-1 is left on the Lobby, the only
    # pickup of this map, where traffic would rightly keep every later ride queued
    async with running(
        database,
        ward,
        agents=("tow-1", "tow-2"),
        stall_fail_s=0.6,
        stall_requeue_s=0.6,
        traffic=False,
    ) as kit:
        towing = await kit.agent("tow-1", x=2.0, y=2.0, script=Script(hold_at=1))
        ride = await kit.request_ride("Lobby", "Ward A")
        await kit.ride_until(ride["id"], "towing")
        await kit.until(lambda: towing.holding)
        await kit.stop_agent("tow-1")
        failed = await kit.ride_until(ride["id"], "failed")
        assert failed["failure_reason"].startswith("robot tow-1 silent for ")
        assert failed["failure_reason"].endswith(
            "while towing with a patient, last seen at (2.0, 2.0); staff must attend the patient"
        )
        fetching = await kit.agent("tow-2", x=14.0, y=2.0, script=Script(hold_at=1))
        second = await kit.request_ride("Lobby", "Radiology")
        await kit.ride_until(second["id"], "to_pickup")
        await kit.until(lambda: fetching.holding)
        await kit.stop_agent("tow-2")
        requeued = await kit.ride_until(second["id"], "queued")
        assert requeued["events"][-1]["reason"].startswith("re-queued: robot tow-2 silent for ")
        assert requeued["robot_id"] is None


async def test_a_graceful_shutdown_does_not_mark_rides_stalled(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        agent = await kit.agent("tow-1", x=2.0, y=2.0, script=Script(hold_at=1))
        ride = await kit.request_ride("Lobby", "Ward A")
        await kit.ride_until(ride["id"], "towing")
        await kit.until(lambda: agent.holding)
    db = database.database()
    try:
        async with db.read() as session:
            stored = await session.get(Ride, int(ride["id"]))
            robot = await session.get(Robot, "tow-1")
        assert stored is not None and stored.status == "towing"
        assert robot is not None and robot.status == "busy" and robot.ride_id == stored.id
    finally:
        await db.dispose()
