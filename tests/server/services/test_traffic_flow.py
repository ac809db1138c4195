"""Traffic management on a real dispatcher with scripted robots on its agent links:
head-on on one tape, a follower, two robots for chargers in a row, a dispatcher restart
while reservations are held."""

from __future__ import annotations

import asyncio
from collections.abc import Callable
from pathlib import Path

import pytest
from server_kit import DatabaseTarget, running

from harness.scripted_robot import ScriptedRobot
from protocol.agent_link import Pose
from tests.routing.traffic.traffic_maps import chargers_in_a_row, corridor_with_spurs
from tests.server.services.traffic_walk import finished, sample, send_home, walking

MIDDLE = (5.6, 14.4)  # [m] x of the tape between the two spurs' junctions


@pytest.fixture
def sqlite_only(tmp_path: Path) -> DatabaseTarget:
    return DatabaseTarget(f"sqlite:///{tmp_path / 'towfleet.db'}")


def in_middle(robot: ScriptedRobot) -> bool:
    return abs(robot.pose.y_m - 2.0) < 0.2 and MIDDLE[0] < robot.pose.x_m < MIDDLE[1]


async def watch(robots: list[ScriptedRobot], until: Callable[[], bool], timeout_s: float) -> list:
    """Sample the robots' (x, y, moving, in the middle stretch) every 10 ms until ``until()``."""
    return await sample(
        robots,
        until,
        timeout_s,
        what=lambda r: (r.pose.x_m, r.pose.y_m, r.speed_mps > 0, in_middle(r)),
    )


async def test_head_on_on_one_tape_one_robot_waits_and_both_arrive(
    sqlite_only: DatabaseTarget,
) -> None:
    async with running(sqlite_only, corridor_with_spurs(), agents=("a", "b"), traffic=True) as kit:
        a = await kit.agent("a", x=2.0, y=2.0, script=walking())
        b = await kit.agent("b", x=18.0, y=2.0, script=walking())
        await send_home(kit, a, "North E")  # east along the tape, then up the east spur
        await send_home(kit, b, "North W")  # west along the same tape: head-on
        first_b = b.orders[0]
        assert first_b.base_end == 0, "b's way is a's: nothing of it is released"
        r = await kit.http.get("/api/v1/traffic", headers=kit.auth())
        wait = next(w for w in r.json()["waits"] if w["robot_id"] == "b")
        assert wait["blocked_by"] == ["a"]
        samples = await watch([a, b], lambda: finished(a) and finished(b), timeout_s=20.0)
        assert not [s for s in samples if s[0][3] and s[1][3]], "both in the middle stretch"
        assert b.orders[-1].order_update_id >= 1 and b.orders[-1].base_end == len(b.order.edges)
        assert b.order.nodes[-1].station == "North W" and a.order.nodes[-1].station == "North E"
        assert min(s[1][0] for s in samples) < MIDDLE[0]  # b did cross the stretch, after a


async def test_a_follower_catching_up_on_the_same_tape_stays_behind_the_leader(
    sqlite_only: DatabaseTarget,
) -> None:
    async with running(
        sqlite_only, corridor_with_spurs(), agents=("lead", "follow"), traffic=True
    ) as kit:
        lead = await kit.agent("lead", x=6.5, y=2.0, script=walking())
        follow = await kit.agent("follow", x=2.0, y=2.0, script=walking())
        await send_home(kit, lead, "East End")
        await send_home(kit, follow, "North E")
        # the leader will pass the east junction the follower turns at: the follower
        # holds back until the leader is through it, rather than catching up on it
        assert follow.orders[0].base_end == 0
        samples = await watch([lead, follow], lambda: finished(lead) and finished(follow), 20.0)
        on_tape = [s for s in samples if abs(s[0][1] - 2.0) < 0.2 and abs(s[1][1] - 2.0) < 0.2]
        assert on_tape and all(f[0] < ld[0] - 1.5 for ld, f in on_tape), "caught up"
        assert follow.orders[-1].order_update_id >= 1
        assert follow.order.nodes[-1].station == "North E"


async def test_two_robots_for_the_chargers_in_a_row_fill_the_far_one_first(
    sqlite_only: DatabaseTarget,
) -> None:
    async with running(sqlite_only, chargers_in_a_row(), agents=("a", "b"), traffic=True) as kit:
        # a, chosen first, stands ahead of b on the one tape: nobody overtakes, so the
        # one sent to the far charger must be the one in front
        a = await kit.agent("a", x=6.0, y=2.0, soc=0.1, script=walking())
        b = await kit.agent("b", x=3.5, y=2.0, soc=0.1, script=walking())
        await kit.until(lambda: a.orders and b.orders, timeout_s=8.0)
        assert a.orders[0].nodes[-1].station == "Charger 2"  # the far one, through Charger 1
        assert b.orders[0].nodes[-1].station == "Charger 1"
        await kit.until(lambda: a.charging and b.charging, timeout_s=20.0)
        r = await kit.http.get("/api/v1/robots", headers=kit.auth())
        assert {x["id"]: x["status"] for x in r.json()} == {"a": "charging", "b": "charging"}


async def test_a_dispatcher_restart_keeps_the_reservations_and_the_waiting_robot_waits(
    database: DatabaseTarget,
) -> None:
    hospital = corridor_with_spurs()
    a = ScriptedRobot("a", Pose(x_m=2.0, y_m=2.0, yaw_rad=0.0), script=walking())
    b = ScriptedRobot("b", Pose(x_m=18.0, y_m=2.0, yaw_rad=0.0), script=walking())
    a.script.hold_at = 1  # a stops on its first edge, holding the tape
    try:
        async with running(database, hospital, agents=("a", "b"), traffic=True) as kit:
            for robot in (a, b):
                await kit.connect(robot)  # not kit.agent: the robots outlive this dispatcher
            await kit.until(lambda: kit.robot_status("a") == kit.robot_status("b") == "idle")
            await send_home(kit, a, "North E")
            await send_home(kit, b, "North W")
            await kit.until(lambda: a.holding and b.awaiting_release)
            held = {(h.robot_id, h.resource) for h in kit.dispatcher.traffic.table.all_holds()}
        # The dispatcher is gone. a drives on; b must not enter what it was not released.
        a.release()
        await watch([a, b], lambda: finished(a), timeout_s=10.0)
        await asyncio.sleep(0.3)
        assert b.node_index == 0 and b.awaiting_release and b.pose.x_m == 18.0
        async with running(database, hospital, agents=("a", "b"), traffic=True) as kit:
            restored = {(h.robot_id, h.resource) for h in kit.dispatcher.traffic.table.all_holds()}
            assert restored == held
            assert kit.dispatcher.traffic.table.waits["b"].by == ("a",)
            for robot in (a, b):
                await kit.connect(robot)
            await watch([a, b], lambda: finished(b), timeout_s=20.0)
            assert b.order.nodes[-1].station == "North W"
            assert b.orders[-1].order_update_id >= 1
    finally:
        a.stop()
        b.stop()
