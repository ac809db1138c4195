"""``orient_for_towing``: the stations to turn round and the turn-arounds to mark, decided
by the towing search, so every ride has a towing route.

Most tests use ``routing_maps.branch_and_ward``: yellow east along y = 3, blue beside
it turning north through an arc at x = 8 into the lab, spurs at x = 14 (ward) and
x = 17 (x-ray). A ride from the ward to the lab tows west past the lab's arc, so it
needs to turn round on the way.
"""

from __future__ import annotations

import math

import pytest
import routing_maps as maps

from protocol.hospital_map import Turnaround
from routing import RoutePlanner
from routing.orientation import orient_for_towing

RADIUS_M = 1.15  # [m] the smallest turn-around the map format allows
ON_TRUNK_EAST = Turnaround(x=16.0, y=3.0, radius_m=RADIUS_M)  # past the ward: no use
BEFORE_LAB_ARC = Turnaround(x=5.5, y=3.1, radius_m=RADIUS_M)  # on blue, 1 m before its arc


def test_a_ride_that_must_turn_round_is_left_unserved_without_a_site() -> None:
    advice = orient_for_towing(maps.branch_and_ward())
    assert advice.turned == ()
    assert advice.turnarounds == ()
    assert advice.unserved == (("ward-1", "lab-1"),)


def test_the_site_marked_is_the_one_the_towing_search_can_use() -> None:
    advice = orient_for_towing(maps.branch_and_ward(), [ON_TRUNK_EAST, BEFORE_LAB_ARC])
    assert (advice.turned, advice.turnarounds, advice.unserved) == ((), (1,), ())
    marked = maps.branch_and_ward(turnarounds=[BEFORE_LAB_ARC.model_dump()])
    route = RoutePlanner(marked).plan("ward-1", "lab-1", mode="towing")
    (turn,) = route.turnarounds
    assert turn.lane_id == "blue-lab" and turn.xy == pytest.approx((5.5, 3.1), abs=0.01)
    # out of the ward, west along yellow, across onto blue and west to the area; then
    # back east 1.0 m, round the arc (1.5 * pi / 2 m) and 3.4 m north to lab-1
    assert [(leg.lane_id, leg.direction) for leg in route.legs] == [
        ("green-ward", -1),
        ("yellow-main", -1),
        ("blue-lab", -1),
        ("blue-lab", 1),
    ]
    assert route.legs[-1].distance_m == pytest.approx(1.0 + 1.5 * math.pi / 2 + 3.4, abs=0.02)


def test_stations_facing_a_dead_end_are_turned_round() -> None:
    # ward-1 faces into the ward (north), xray-1 out of the x-ray room (south)
    hospital = maps.branch_and_ward(ward_yaw=math.pi / 2, xray_yaw=-math.pi / 2)
    advice = orient_for_towing(hospital, [ON_TRUNK_EAST, BEFORE_LAB_ARC])
    assert advice.turned == ("ward-1", "xray-1")
    assert advice.turnarounds == (1,) and advice.unserved == ()


def test_no_site_is_marked_where_every_ride_routes_without_one() -> None:
    marked = maps.branch_and_ward(turnarounds=[BEFORE_LAB_ARC.model_dump()])
    advice = orient_for_towing(marked, [ON_TRUNK_EAST, BEFORE_LAB_ARC])
    assert (advice.turned, advice.turnarounds, advice.unserved) == ((), (), ())


def test_stations_no_lane_joins_are_no_unserved_ride() -> None:
    advice = orient_for_towing(maps.islands())
    assert (advice.turned, advice.unserved) == ((), ())
