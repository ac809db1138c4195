"""Making way on a crowded tape: robots standing one behind another on a robot's way are
sent aside one after another, though no way aside is free in full when the first is asked;
a robot standing where a ride's route goes on past it does not keep the ride unassigned."""

from __future__ import annotations

from pathlib import Path

import pytest
from server_kit import DatabaseTarget, running

from routing.traffic import resources_for
from server.db.session import Database
from server.services.event_bus import EventBus
from server.services.fleet import Fleet
from server.services.floor_plan import FloorPlan
from server.services.traffic import TrafficService
from tests.routing.traffic.traffic_maps import corridor_with_bays
from tests.server.services.traffic_walk import finished, sample, send_home, walking


@pytest.fixture
def sqlite_only(tmp_path: Path) -> DatabaseTarget:
    return DatabaseTarget(f"sqlite:///{tmp_path / 'towfleet.db'}")


async def test_two_robots_standing_in_a_row_make_way_one_after_the_other(
    sqlite_only: DatabaseTarget,
) -> None:
    hospital = corridor_with_bays()
    async with running(sqlite_only, hospital, agents=("w", "y1", "y2"), traffic=True) as kit:
        w = await kit.agent("w", x=2.0, y=2.0, script=walking())
        y1 = await kit.agent("y1", x=8.0, y=2.0, script=walking())
        y2 = await kit.agent("y2", x=12.0, y=2.0, script=walking())
        traffic = kit.dispatcher.traffic
        assert traffic is not None
        await kit.until(lambda: all(traffic.table.standing_at.get(r) for r in ("y1", "y2")))
        await send_home(kit, w, "East End")  # through both standing robots
        assert w.orders[0].base_end == 0, "y1 and y2 stand on w's way: nothing is released"
        assert traffic.table.waits["w"].by == ("y1", "y2")
        # y1's way to a bay runs through y2, which stands too: y1 is sent all the same
        # (it waits behind y2), and y2 ahead of it to the far bay
        samples = await sample(
            [w, y1, y2],
            lambda: finished(w) and finished(y1) and finished(y2),
            timeout_s=30.0,
            what=lambda r: (r.pose.x_m, r.pose.y_m),
        )
        assert w.order.nodes[-1].station == "East End"
        assert {y1.order.nodes[-1].station, y2.order.nodes[-1].station} == {"Bay 1", "Bay 2"}
        assert y1.order.order_id.startswith("return-y1-")
        # nobody passed anybody on the one tape: the order along it stayed w, y1, y2
        on_tape = [s for s in samples if all(abs(p[1] - 2.0) < 0.2 for p in s)]
        assert on_tape and all(s[0][0] < s[1][0] < s[2][0] for s in on_tape)
        assert traffic.figures.unresolved == 0 and not traffic.table.waits


def test_a_robot_standing_in_a_row_keeps_rides_out_but_one_on_a_junction_is_asked_aside(
    tmp_path: Path,
) -> None:
    hospital = corridor_with_bays()
    floor = FloorPlan(hospital, transfer_cost_m=5.0)
    traffic = TrafficService(
        db=Database(f"sqlite:///{tmp_path / 'towfleet.db'}"),
        bus=EventBus(),
        fleet=Fleet(),
        floor=floor,
        resources=resources_for(hospital),
    )
    rm = traffic.resources
    traffic.table.stand("p", rm.at("bays", 3.0), xy=(20.0, 5.0))  # parked in Bay 1
    to_bay_2 = floor.route_from_pose(2.0, 2.0, "Bay 2", mode="any")
    assert traffic.passes_occupied("r", to_bay_2) == "slot:Bay 1 (robot p stands there)"
    traffic.in_the_way.clear()
    junction = rm.at("main", 19.0)
    traffic.table.stand("p", junction, xy=(20.0, 2.0))  # on the junction instead
    assert rm.resources[junction].kind == "junction"
    to_east = floor.route_from_pose(2.0, 2.0, "East End", mode="any")
    assert traffic.passes_occupied("r", to_east) is None, "it can leave ahead of r"
    # asked aside off r's whole way, not only off the junction (else it parks further on it)
    assert set(traffic.in_the_way) == {"p"}
    assert {junction, "slot:East End"} <= traffic.in_the_way["p"]
