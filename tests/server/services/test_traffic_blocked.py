"""A resource reported blocked: nobody is granted it, and past the limit the route goes
round it over another lane colour where the map has one."""

from __future__ import annotations

from datetime import UTC, datetime, timedelta

from routing.traffic import TrafficTable, resources_for
from routing.traffic.allocation import Plan
from server.services.event_bus import EventBus
from server.services.fleet import Fleet
from server.services.floor_plan import FloorPlan
from server.services.traffic_blocked import BLOCKED_LIMIT_S, Blockages
from tests.routing.traffic.traffic_maps import tape_with_a_loop


def test_a_bed_on_the_blue_tape_sends_the_route_round_the_red_loop() -> None:
    hospital = tape_with_a_loop()
    rm = resources_for(hospital)
    table = TrafficTable(rm)
    bus, fleet = EventBus(), Fleet()
    floor = FloorPlan(hospital, transfer_cost_m=5.0)
    blockages = Blockages(table=table, bus=bus, fleet=fleet, floor=floor)
    events = bus.subscribe()
    # the robot stands at x = 8 facing a bed on the blue tape
    fleet.live_of("tow-1").pose = (8.0, 2.0, 0.0)
    since = datetime.now(UTC) - timedelta(seconds=BLOCKED_LIMIT_S + 1)
    resource = blockages.on_blocked("tow-1", what="a parked bed", since=since)
    assert resource == rm.at("main", 7.0)
    assert table.blocked[resource] == "a parked bed (reported by tow-1)"
    first = events.queue.get_nowait()
    assert first is not None and first.type == "traffic.blocked"
    assert first.data["what"] == "a parked bed"
    # nobody else is granted it
    other = Plan([rm.steps("main", 0.5, 16.5, 1)], rm.at("main", 16.5))
    grant = table.admit("tow-2", other)
    assert grant.refusal is not None and grant.refusal.reason.startswith(f"{resource} is blocked")
    # from west of the bed the way to East goes round the red loop, never over the bed
    fleet.live_of("tow-2").pose = (2.0, 2.0, 0.0)
    route = blockages.detour("tow-2", "East", towing=False)
    assert route is not None and "red" in route.colors
    lo, hi = (min(p.s_start_m for p in rm.resources[resource].pieces),
              max(p.s_end_m for p in rm.resources[resource].pieces))  # fmt: skip
    for leg in route.legs:
        if leg.lane_id == "main":
            a, b = sorted((leg.start_s_m, leg.end_s_m))
            assert b <= lo + 1e-6 or a >= hi - 1e-6, (leg, lo, hi)
    blockages.on_unblocked(resource)
    assert blockages.detour("tow-2", "East", towing=False) is None
    assert table.extend("tow-2").refusal is None
