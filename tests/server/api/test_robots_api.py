"""Robots: registration, reads, and operator commands reaching the simulated agent."""

from __future__ import annotations

import asyncio

import pytest
from server_kit import DatabaseTarget, Kit, running

from harness.scripted_robot import Script
from protocol.agent_link import InstantAction
from protocol.hospital_map import HospitalMap
from server.db.models import Robot

ROBOT_FIELDS = {
    "id",
    "name",
    "status",
    "status_reason",
    "connected",
    "battery_soc",
    "pose",
    "mode",
    "speed_mps",
    "cross_track_m",
    "ride_id",
    "last_seen_at",
    "blocked",
}


async def _command(kit: Kit, robot_id: str, command: str, role: str = "admin") -> dict[str, object]:
    r = await kit.http.post(f"/api/v1/robots/{robot_id}/{command}", headers=kit.auth(role))
    return {"code": r.status_code, **r.json()}


async def test_registering_and_reading_robots(database: DatabaseTarget, ward: HospitalMap) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        r = await kit.http.post(
            "/api/v1/robots", json={"id": "tow-9", "name": "Tow 9"}, headers=kit.auth("admin")
        )
        assert r.status_code == 201
        assert r.json()["status"] == "offline" and r.json()["connected"] is False
        renamed = await kit.http.post(
            "/api/v1/robots", json={"id": "tow-9", "name": "Tow Nine"}, headers=kit.auth("admin")
        )
        assert renamed.status_code == 200 and renamed.json()["name"] == "Tow Nine"
        bad = await kit.http.post(
            "/api/v1/robots", json={"id": "../x", "name": "x"}, headers=kit.auth("admin")
        )
        assert bad.status_code == 422 and bad.json()["detail"][0]["loc"] == ["body", "id"]
        await kit.agent("tow-1", x=6.0, y=2.0, soc=0.8)
        robots = (await kit.http.get("/api/v1/robots", headers=kit.auth())).json()
        assert [r["id"] for r in robots] == ["tow-1", "tow-9"]
        live = robots[0]
        assert set(live) == ROBOT_FIELDS
        assert live["connected"] is True and live["status"] == "idle"
        assert live["pose"] == {"x": 6.0, "y": 2.0, "yaw_rad": 0.0}
        assert live["battery_soc"] == 0.8
        assert live["blocked"] is None  # no obstacle has held it
        missing = await kit.http.get("/api/v1/robots/nope", headers=kit.auth())
        assert missing.status_code == 404 and missing.json()["detail"] == "robot nope not found"
        offline = await _command(kit, "tow-9", "pause", role="staff")
        assert offline["code"] == 409
        assert offline["detail"] == "robot tow-9 is not connected; the command cannot be delivered"


@pytest.mark.slow
async def test_pause_estop_release_resume_reach_the_agent_and_follow_the_table(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        agent = await kit.agent("tow-1", x=6.0, y=2.0)
        paused = await _command(kit, "tow-1", "pause", role="staff")
        assert paused["status"] == "paused" and agent.paused
        estopped = await _command(kit, "tow-1", "estop", role="staff")
        assert estopped["status"] == "estopped" and agent.estopped
        refused = await _command(kit, "tow-1", "resume")
        assert refused["code"] == 409
        assert refused["detail"] == "robot tow-1 is estopped, not paused; nothing to resume"
        released = await _command(kit, "tow-1", "release")
        assert released["status"] == "paused" and not agent.estopped
        resumed = await _command(kit, "tow-1", "resume")
        assert resumed.get("status") == "idle" and not agent.paused, resumed
        kinds = [a.action_type for a in agent.actions]
        assert kinds == ["pause", "estop", "release_estop", "resume"]


@pytest.mark.slow
async def test_states_sent_before_the_agent_took_a_release_do_not_undo_it(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    """The race a loaded machine showed, made certain: the agent sits on the release.

    Until it applies it, every state it sends still says e-stopped; the dispatcher
    (forced to act on each) keeps the operator's release, and a resume goes through.
    """
    async with running(database, ward, agents=("tow-1",), command_ack_timeout_s=60.0) as kit:
        agent = await kit.agent("tow-1", x=6.0, y=2.0)
        assert (await _command(kit, "tow-1", "estop", role="staff"))["status"] == "estopped"
        gate = asyncio.Event()
        take = agent.on_instant_action

        async def slow_release(action: InstantAction) -> None:
            if action.action_type == "release_estop":
                await gate.wait()
            await take(action)

        agent.on_instant_action = slow_release  # type: ignore[method-assign]
        released = await _command(kit, "tow-1", "release")
        assert released["status"] == "paused" and agent.estopped
        live = kit.dispatcher.fleet.live_of("tow-1")
        for _ in range(3):  # three stale states, each acted on in full
            seen = live.last_seen_at
            live.persisted_monotonic = 0.0
            await kit.until(lambda seen=seen: live.last_seen_at != seen)
        assert kit.robot_status("tow-1") == "paused"
        resumed = await _command(kit, "tow-1", "resume")
        assert resumed["code"] == 200 and resumed["status"] == "idle"
        gate.set()
        await kit.until(lambda: not agent.estopped and not agent.paused)
        await kit.until(lambda: live.commanded is None)  # a state shows both commands
        for _ in range(2):  # one link handles states in turn: the one before each is done
            seen = live.last_seen_at
            live.persisted_monotonic = 0.0
            await kit.until(lambda seen=seen: live.last_seen_at != seen)
        robot = (await kit.http.get("/api/v1/robots/tow-1", headers=kit.auth())).json()
        assert robot["status"] == "idle" and robot["status_reason"].startswith("resume by token:")


@pytest.mark.slow
async def test_a_robot_that_does_not_take_a_release_shows_e_stopped_again(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",), command_ack_timeout_s=0.5) as kit:
        agent = await kit.agent("tow-1", x=6.0, y=2.0)
        assert (await _command(kit, "tow-1", "estop", role="staff"))["status"] == "estopped"
        take = agent.on_instant_action

        async def ignore_release(action: InstantAction) -> None:
            if action.action_type != "release_estop":
                await take(action)

        agent.on_instant_action = ignore_release  # type: ignore[method-assign]
        assert (await _command(kit, "tow-1", "release"))["status"] == "paused"
        await kit.until(lambda: kit.robot_status("tow-1") == "estopped", timeout_s=5.0)
        robot = (await kit.http.get("/api/v1/robots/tow-1", headers=kit.auth())).json()
        assert robot["status_reason"] == "e-stop on the robot"


async def test_an_e_stop_pressed_on_the_robot_shows_in_the_fleet(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        agent = await kit.agent("tow-1", x=6.0, y=2.0)
        agent.estopped = True
        await kit.until(lambda: kit.robot_status("tow-1") == "estopped")
        robot = (await kit.http.get("/api/v1/robots/tow-1", headers=kit.auth())).json()
        assert robot["status_reason"] == "e-stop on the robot"


@pytest.mark.slow
async def test_service_changes_and_charging(database: DatabaseTarget, ward: HospitalMap) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        agent = await kit.agent("tow-1", x=12.0, y=2.0, script=Script(hold_at=1))
        ride = await kit.request_ride("Lobby", "Ward A")
        await kit.ride_until(ride["id"], "to_pickup")
        busy = await _command(kit, "tow-1", "out-of-service")
        assert busy["code"] == 409
        assert busy["detail"] == f"robot tow-1 holds ride {ride['id']}; cancel or finish it first"
        await kit.http.post(f"/api/v1/rides/{ride['id']}/cancel", headers=kit.auth())
        await kit.until(lambda: kit.robot_status("tow-1") == "idle")
        out = await _command(kit, "tow-1", "out-of-service")
        assert out["status"] == "out_of_service"
        back = await _command(kit, "tow-1", "in-service")
        assert back["status"] == "idle"
        agent.script.hold_at = None
        charging = await _command(kit, "tow-1", "charge")
        assert charging["status"] == "charging"
        charge = agent.orders[-1]
        assert charge.nodes[-1].station == "Charger 2"  # 12 m right, 2 up the green lane
        assert [a.action_type for a in charge.nodes[-1].actions] == ["charge"]


async def test_in_service_never_makes_a_robot_that_holds_a_ride_idle(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        await kit.agent("tow-1", x=12.0, y=2.0, script=Script(hold_at=1))
        ride = await kit.request_ride("Lobby", "Ward A")
        await kit.ride_until(ride["id"], "to_pickup")
        async with kit.dispatcher.db.write() as session:  # a fault that kept its ride
            robot = await session.get(Robot, "tow-1")
            assert robot is not None
            robot.status = "fault"
        back = await _command(kit, "tow-1", "in-service")
        assert (back["code"], back["detail"]) == (
            409,
            f"robot tow-1 holds ride {ride['id']}; cancel or finish it first",
        )
        robot_now = (await kit.http.get("/api/v1/robots/tow-1", headers=kit.auth())).json()
        assert (robot_now["status"], robot_now["ride_id"]) == ("fault", ride["id"])


@pytest.mark.slow
async def test_a_low_idle_robot_goes_to_charge_and_is_idle_again_once_charged(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, agents=("tow-1",)) as kit:
        agent = await kit.agent("tow-1", x=6.0, y=2.0, soc=0.1, script=Script(charge_per_step=0.3))
        await kit.until(lambda: kit.robot_status("tow-1") == "charging")
        assert agent.orders[-1].nodes[-1].station == "Charger 1"  # 1 m away on blue
        await kit.until(lambda: kit.robot_status("tow-1") == "idle")
        robot = (await kit.http.get("/api/v1/robots/tow-1", headers=kit.auth())).json()
        assert robot["status_reason"].startswith("charged to ")
        assert robot["battery_soc"] >= 0.95
        await kit.until(lambda: any(a.action_type == "cancel" for a in agent.actions))
