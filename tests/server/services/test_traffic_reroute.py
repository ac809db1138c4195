"""A bed parked on a robot's way: where the map has no way round, the robot waits and
staff see it blocked; where another lane colour goes round, its order is replaced by
the way round it."""

from __future__ import annotations

from pathlib import Path

import pytest
from server_kit import DatabaseTarget, Kit, running

from harness.scripted_robot import Script
from server.services.traffic_blocked import BLOCKED_LIMIT_S
from tests.routing.traffic.traffic_maps import (
    corridor_with_spurs,
    loop_with_a_ward,
    tape_with_a_loop,
)
from tests.server.services.traffic_walk import TIME_SCALE, finished, sample, send_home

HELD_S = BLOCKED_LIMIT_S + 5.0  # [s] the agent has waited this long when it reports


@pytest.fixture
def sqlite_only(tmp_path: Path) -> DatabaseTarget:
    return DatabaseTarget(f"sqlite:///{tmp_path / 'towfleet.db'}")


def held_at_start() -> Script:
    """Walking, stopped before its first edge (the bed right in front) until released."""
    return Script(step_s=None, time_scale=TIME_SCALE, hold_at=1)


async def traffic_of(kit: Kit) -> dict:
    r = await kit.http.get("/api/v1/traffic", headers=kit.auth())
    assert r.status_code == 200, r.text
    return r.json()  # type: ignore[no-any-return]


async def test_a_bed_on_the_only_way_the_robot_waits_and_staff_see_it_blocked(
    sqlite_only: DatabaseTarget,
) -> None:
    async with running(sqlite_only, corridor_with_spurs(), agents=("a", "b"), traffic=True) as kit:
        a = await kit.agent("a", x=7.0, y=2.0, script=held_at_start())
        await send_home(kit, a, "East End")  # east along the one tape
        b = await kit.agent("b", x=2.0, y=2.0, script=held_at_start())
        b.release()
        await a.report_blocked("object", for_s=HELD_S)
        await kit.until(lambda: kit.dispatcher.traffic.table.blocked, timeout_s=5.0)
        r = await kit.http.get("/api/v1/robots/a", headers=kit.auth())
        assert r.json()["blocked"]["obstacle"] == "object"
        assert r.json()["blocked"]["reason"] == "blocked by an object 0.60 m ahead for 25 s"
        [blocked] = (await traffic_of(kit))["blocked"]
        assert blocked["what"] == "object (reported by a)"
        # b's way east runs through the blocked stretch: nothing of it is released
        await send_home(kit, b, "North E")
        assert b.orders[-1].base_end == 0
        wait = next(w for w in (await traffic_of(kit))["waits"] if w["robot_id"] == "b")
        assert wait["reason"] == f"{blocked['resource']} is blocked: object (reported by a)"
        # past the limit and with no way round, the dispatcher leaves a's order alone
        await kit.dispatcher.assign()
        assert [o.order_id for o in a.orders] == [a.orders[0].order_id]
        assert a.orders[0].order_update_id == 0
        # the bed is taken away: a drives on, b after it
        await a.report_clear(after_s=HELD_S + 10)
        a.release()
        await sample([a, b], lambda: finished(a) and finished(b), 20.0, what=lambda r: r.pose)
        assert (await traffic_of(kit))["blocked"] == []
        assert b.order.nodes[-1].station == "North E" and b.orders[-1].order_update_id >= 1


async def test_a_bed_on_the_blue_tape_the_robot_is_routed_round_the_red_loop(
    sqlite_only: DatabaseTarget,
) -> None:
    async with running(sqlite_only, tape_with_a_loop(), agents=("a",), traffic=True) as kit:
        a = await kit.agent("a", x=8.0, y=2.0, script=held_at_start())
        first = await send_home(kit, a, "East")
        assert {e.color for e in first.edges} == {"blue"}
        await a.report_blocked("object", for_s=HELD_S)
        await kit.until(lambda: len(a.orders) > 1, timeout_s=5.0)
        detour = a.orders[-1]
        assert detour.order_id != first.order_id and detour.order_id.startswith("return-a-")
        assert "red" in {e.color for e in detour.edges}
        assert detour.nodes[-1].station == "East"
        a.release()
        samples = await sample([a], lambda: finished(a), 20.0, what=lambda r: r.pose)
        # round the loop (y = 6), never along the blue tape past where the bed stands
        assert max(s[0].y_m for s in samples) > 5.9
        on_bed = [s[0] for s in samples if abs(s[0].y_m - 2.0) < 0.2 and 8.5 < s[0].x_m < 14.0]
        assert not on_bed, on_bed[:3]
        # the bed has not been seen to go: a's unblocked (it no longer faces it) keeps it
        await a.report_clear(after_s=HELD_S + 1)
        await kit.until(lambda: kit.dispatcher.fleet.live_of("a").blocked is None)
        assert len((await traffic_of(kit))["blocked"]) == 1


async def test_a_ride_before_its_pickup_is_routed_round_a_bed_and_completes(
    sqlite_only: DatabaseTarget,
) -> None:
    async with running(sqlite_only, loop_with_a_ward(), agents=("r", "a"), traffic=True) as kit:
        r = await kit.agent("r", x=2.0, y=2.0, script=held_at_start())
        ride = await kit.request_ride("Ward", "Lab")
        await kit.until(lambda: r.orders, timeout_s=5.0)
        first = r.orders[0]
        assert {e.color for e in first.edges} == {"blue"}
        # a robot ahead on the tape meets a bed there and says so
        a = await kit.agent("a", x=8.0, y=2.0, script=held_at_start())
        await send_home(kit, a, "East")
        await a.report_blocked("object", for_s=HELD_S)
        await kit.until(lambda: len(r.orders) > 1, timeout_s=5.0)
        detour = r.orders[-1]
        assert detour.order_id != first.order_id and detour.order_id.startswith("ride-")
        assert "red" in {e.color for e in detour.edges}
        stored = await kit.ride(ride["id"])
        assert stored["status"] in ("assigned", "to_pickup")
        # the ride's marks moved with it: docked at Ward, undocked at Lab, completed
        r.release()
        a.release()
        await kit.ride_until(ride["id"], "completed", timeout_s=30.0)
        stations = [n.station for n in detour.nodes if n.actions]
        assert stations == ["Ward", "Lab"]


async def test_a_robot_held_by_another_robot_blocks_no_resource(
    sqlite_only: DatabaseTarget,
) -> None:
    async with running(sqlite_only, corridor_with_spurs(), agents=("a",), traffic=True) as kit:
        a = await kit.agent("a", x=7.0, y=2.0, script=held_at_start())
        await send_home(kit, a, "East End")
        await a.report_blocked("robot", for_s=HELD_S)
        await kit.until(lambda: kit.dispatcher.fleet.live_of("a").blocked is not None)
        r = await kit.http.get("/api/v1/robots/a", headers=kit.auth())
        assert r.json()["blocked"]["reason"] == "blocked by a robot 0.60 m ahead for 25 s"
        assert (await traffic_of(kit))["blocked"] == []
