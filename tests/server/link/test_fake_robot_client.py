"""``towfleet agent-link-client``: the scripted fake robot on the real link and hub."""

from __future__ import annotations

import asyncio
import math
import os
import sys
from collections.abc import AsyncIterator
from contextlib import asynccontextmanager
from pathlib import Path

import pytest
from link_loopback import LoopbackDispatcher, RecordingListener, Tokens

from harness.scripted_robot import ScriptedRobot, ScriptName, named_script
from protocol.agent_link import Event, InstantAction, Order, Pose, State
from protocol.hospital_map import HospitalMap, load_map, parse_map
from robot_agent.link_client import AgentLinkClient, LinkClientSettings
from routing import plan_route, plan_route_from_pose
from routing.orders import ride_order

REPO = Path(__file__).resolve().parents[3]
FAST = dict(time_scale=80.0)  # 40 m of lane in about a second


def hospital() -> HospitalMap:
    """Green U from S (1, 2) round to G (19, 2), 32 m; red across at y = 3."""
    lanes = [("green", [[1, 1], [1, 9], [19, 9], [19, 1]]), ("red", [[1, 3], [19, 3]])]
    stations = [
        ("S", "pickup", "green", 1, 2, math.pi / 2),
        ("G", "destination", "green", 19, 2, -math.pi / 2),
    ]
    return parse_map(
        {
            "format_version": 1,
            "name": "fake robot",
            "floor": {"size_m": [20, 10]},
            "lanes": [{"id": i, "color": i, "rgb": [0, 160, 0], "path": p} for i, p in lanes],
            "stations": [
                {"name": n, "kind": k, "lane": lane, "pose": {"x": x, "y": y, "yaw_rad": yaw}}
                for n, k, lane, x, y, yaw in stations
            ],
        }
    )


START = Pose(x_m=10.0, y_m=3.0, yaw_rad=math.pi)


def ride(order_id: str = "ride-1") -> Order:
    h = hospital()
    return ride_order(
        order_id,
        hospital=h,
        to_pickup=plan_route_from_pose(h, START.x_m, START.y_m, "S", mode="any"),
        pickup="S",
        towing=plan_route(h, "S", "G", mode="towing"),
        destination="G",
    )


@asynccontextmanager
async def fake_robot(
    dispatcher: LoopbackDispatcher, token: str, script: ScriptName = "rides"
) -> AsyncIterator[ScriptedRobot]:
    robot = ScriptedRobot("r1", START, battery_soc=0.8, script=named_script(script, **FAST))
    client = AgentLinkClient(
        dispatcher.url, "r1", token, robot, settings=LinkClientSettings(state_rate_hz=20)
    )
    robot.client = client
    task = asyncio.create_task(client.run())
    try:
        await client.wait_connected(3.0)
        yield robot
    finally:
        await client.close()
        await asyncio.wait_for(task, 3.0)


def events(listener: RecordingListener) -> list[Event]:
    return [e for e in listener.of("event") if isinstance(e, Event)]


@pytest.mark.e2e
async def test_a_ride_is_driven_docked_towed_and_undocked(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    order = ride()
    async with fake_robot(dispatcher, tokens.r1) as robot:
        await dispatcher.hub.send_order("r1", order)
        await listener.wait_for(lambda: any(e.kind == "completed" for e in events(listener)), 10.0)
        await listener.wait_for(lambda: listener.of("state")[-1].order_status == "finished")  # type: ignore[attr-defined]
    got = events(listener)
    assert [(e.kind, e.station) for e in got] == [
        ("arrived", "S"),
        ("docked", "S"),
        ("arrived", "G"),
        ("undocked", "G"),
        ("completed", None),
    ]
    assert [e.seq for e in got] == [1, 2, 3, 4, 5]
    assert all(e.order_id == "ride-1" for e in got)
    final = listener.of("state")[-1]
    assert isinstance(final, State)
    assert math.dist((final.pose.x_m, final.pose.y_m), (19.0, 2.0)) < 0.05
    assert final.pose.yaw_rad == pytest.approx(-math.pi / 2)
    assert (final.mode, final.last_node_index, final.driving) == (
        "idle",
        len(order.nodes) - 1,
        False,
    )
    driven_m = sum(e.distance_m for e in order.edges)
    assert robot.battery_soc == pytest.approx(0.8 - driven_m * 0.0008, abs=1e-3)
    # On the way it reported towing along the U, with a pose on the lane.
    towing = [
        s for s in listener.of("state") if isinstance(s, State) and s.mode == "towing" and s.driving
    ]
    assert towing and all(s.pose.y_m >= 2.0 - 1e-6 for s in towing)


async def test_dock_fail_reports_the_reason(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    async with fake_robot(dispatcher, tokens.r1, "dock-fail"):
        await dispatcher.hub.send_order("r1", ride())
        await listener.wait_for(
            lambda: any(e.kind == "dock_failed" for e in events(listener)), 10.0
        )
        await listener.wait_for(lambda: listener.of("state")[-1].order_status == "failed")  # type: ignore[attr-defined]
    # as on the agent: the dock_failed alone says the order failed (no order_failed after)
    kinds = [e.kind for e in events(listener)]
    assert kinds == ["arrived", "dock_failed"]
    assert "casters missed the ramp" in (events(listener)[1].reason or "")


async def test_lane_lost_stops_the_robot_with_a_fatal_error(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    async with fake_robot(dispatcher, tokens.r1, "lane-lost") as robot:
        await dispatcher.hub.send_order("r1", ride())
        await listener.wait_for(lambda: any(e.kind == "lane_lost" for e in events(listener)), 10.0)
        await listener.wait_for(lambda: listener.of("state")[-1].order_status == "failed")  # type: ignore[attr-defined]
        state = robot.current_state()
    # as on the agent: lane_lost alone, worded as the agent words it (no order_failed after)
    assert [e.kind for e in events(listener)] == ["arrived", "docked", "lane_lost"]
    assert events(listener)[2].reason == (
        "lane green (green) lost on edge e2 at (10.00, 9.00): no tape in view"
    )
    assert [(e.code, e.level) for e in state.errors] == [("lane_lost", "fatal")]
    assert (state.mode, state.speed_mps, state.order_status) == ("towing", 0.0, "failed")


@pytest.mark.e2e
async def test_pause_holds_the_robot_and_resume_finishes_the_ride(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    async with fake_robot(dispatcher, tokens.r1) as robot:
        await dispatcher.hub.send_order("r1", ride())
        await listener.wait_for(lambda: any(e.kind == "docked" for e in events(listener)), 10.0)
        await dispatcher.hub.send_instant_action(
            "r1", InstantAction(action_id="p", action_type="pause")
        )
        await listener.wait_for(lambda: robot.paused)
        await asyncio.sleep(0.1)
        held = robot.pose
        await asyncio.sleep(0.4)
        assert robot.pose == held and robot.current_state().order_status == "paused"
        await dispatcher.hub.send_instant_action(
            "r1", InstantAction(action_id="r", action_type="resume")
        )
        await listener.wait_for(lambda: any(e.kind == "completed" for e in events(listener)), 10.0)


async def test_estop_release_leaves_the_robot_paused(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    async with fake_robot(dispatcher, tokens.r1) as robot:
        await dispatcher.hub.send_order("r1", ride())
        await dispatcher.hub.send_instant_action(
            "r1", InstantAction(action_id="e", action_type="estop")
        )
        await listener.wait_for(lambda: robot.estopped)
        busy = ride("ride-2")
        await dispatcher.hub.send_order("r1", busy)
        await listener.wait_for(lambda: any(e.kind == "order_failed" for e in events(listener)))
        await dispatcher.hub.send_instant_action(
            "r1", InstantAction(action_id="x", action_type="release_estop")
        )
        await listener.wait_for(lambda: not robot.estopped)
        held = robot.pose
        await asyncio.sleep(0.3)
        assert robot.paused and robot.pose == held
    failed = [e for e in events(listener) if e.kind == "order_failed"]
    assert [(e.order_id, e.reason) for e in failed] == [("ride-2", "e-stopped; cancel it first")]


async def test_a_resent_order_is_ignored_and_another_supersedes_it(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    order = ride()
    async with fake_robot(dispatcher, tokens.r1) as robot:
        await dispatcher.hub.send_order("r1", order)
        await dispatcher.hub.send_order("r1", order)  # e.g. resent after a reconnect
        await listener.wait_for(lambda: robot.order is not None and robot.speed_mps > 0)
        await dispatcher.hub.send_order("r1", ride("ride-2"))  # e.g. a ride for a robot going home
        await listener.wait_for(
            lambda: robot.order is not None and robot.order.order_id == "ride-2"
        )
        await dispatcher.hub.send_instant_action(
            "r1", InstantAction(action_id="c", action_type="cancel", order_id="ride-2")
        )
        await listener.wait_for(lambda: any(e.kind == "cancelled" for e in events(listener)))
        assert robot.current_state().order_status == "cancelled"
    assert not [e for e in events(listener) if e.kind == "order_failed"]
    assert [e.order_id for e in events(listener) if e.kind == "cancelled"] == ["ride-2"]


async def test_with_a_patient_on_board_an_order_that_does_not_tow_is_refused(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    async with fake_robot(dispatcher, tokens.r1) as robot:
        await dispatcher.hub.send_order("r1", ride())
        await listener.wait_for(lambda: robot.docked)
        await dispatcher.hub.send_order("r1", ride("ride-2"))  # starts with a standalone leg
        await listener.wait_for(lambda: any(e.kind == "order_failed" for e in events(listener)))
        assert robot.order is not None and robot.order.order_id == "ride-1"
    failed = [(e.order_id, e.reason) for e in events(listener) if e.kind == "order_failed"]
    assert failed == [("ride-2", "order ride-2 refused: a patient is on board and it does not tow")]


@pytest.mark.e2e
async def test_the_command_exits_2_naming_the_refusal(dispatcher: LoopbackDispatcher) -> None:
    proc = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "cli.main", "agent-link-client", "--url", dispatcher.url,
        "--robot", "r1", "--token", "tft_aaaaaaaaaaaa_" + "x" * 43, "--pose", "0", "0", "0",
        cwd=REPO, stderr=asyncio.subprocess.PIPE, env={**os.environ, "PYTHONPATH": str(REPO)},
    )  # fmt: skip
    _, err = await asyncio.wait_for(proc.communicate(), 30.0)
    assert proc.returncode == 2
    assert err.decode().strip().splitlines()[-1] == (
        "towfleet agent-link-client: error: the dispatcher refused robot 'r1' (4401): "
        "a valid bearer token is required"
    )


@pytest.mark.e2e
async def test_the_command_runs_a_robot_from_a_map_station(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    proc = await asyncio.create_subprocess_exec(
        sys.executable, "-m", "cli.main", "agent-link-client", "--url", dispatcher.url,
        "--robot", "r1", "--map", str(REPO / "maps" / "demo_hospital.yaml"), "--station", "lobby-1",
        "--duration-s", "1.5",
        cwd=REPO, stderr=asyncio.subprocess.PIPE,
        env={**os.environ, "PYTHONPATH": str(REPO), "TOWFLEET_AGENT_TOKEN": tokens.r1},
    )  # fmt: skip
    _, err = await asyncio.wait_for(proc.communicate(), 30.0)
    assert proc.returncode == 0, err.decode()
    assert listener.kinds() == ["connect", "disconnect"]
    states = [s for s in listener.of("state") if isinstance(s, State)]
    assert len(states) >= 3
    lobby = load_map(REPO / "maps" / "demo_hospital.yaml").station("lobby-1").pose
    assert states[-1].pose == Pose(x_m=lobby.x, y_m=lobby.y, yaw_rad=lobby.yaw_rad)
    assert "agent link up" in err.decode()


async def test_telemetry_shows_the_lane_points_ahead(
    dispatcher: LoopbackDispatcher, tokens: Tokens, listener: RecordingListener
) -> None:
    async with fake_robot(dispatcher, tokens.r1) as robot:
        assert robot.telemetry() is None  # idle: nothing to show
        await dispatcher.hub.send_order("r1", ride())
        await listener.wait_for(lambda: robot.speed_mps > 0 and robot.mode == "towing", 10.0)
        telemetry = robot.telemetry()
        here = (robot.pose.x_m, robot.pose.y_m)
    assert telemetry is not None and 2 <= len(telemetry.waypoints) <= 8
    first = math.dist(here, telemetry.waypoints[0])
    assert 0.17 <= first <= 0.25 + 1e-6  # 0.25 m along the lane (shorter across a corner)
    # Every point is on the green U: on x = 1, y = 9 or x = 19.
    assert all(min(abs(x - 1), abs(y - 9), abs(x - 19)) < 1e-6 for x, y in telemetry.waypoints)
