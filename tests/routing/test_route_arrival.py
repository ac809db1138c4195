"""Towing routes leave the pickup and reach the destination the way their chairs face.

Most tests use ``routing_maps.radiology_loop``: blue along y = 6, red along
y = 2 (drawn west to east) linked to blue by green stubs at x = 3 and x = 17.
A chair towed east along blue can only go round the loop clockwise, so red is
driven westward when entered from its east end and eastward from its west end.
"""

from __future__ import annotations

import math

import pytest
import routing_maps as maps
from route_checks import arrives_deg, assert_tows_forward, leaves_deg

from routing import RouteError, RoutePlanner
from routing.orders import ride_order
from routing.route import TURNAROUND_TIME_S


def test_a_destination_reached_from_both_ends_is_approached_facing_its_yaw() -> None:
    hospital = maps.radiology_loop()
    planner = RoutePlanner(hospital)
    route = planner.plan("ward-1", "radiology-2", mode="towing")
    # radiology-2 faces west: in at red's east end, 26 m, rather than 12 m from its west end
    assert [(leg.lane_id, leg.direction) for leg in route.legs] == [
        ("blue-main", 1),
        ("green-east", 1),
        ("red-radiology", -1),
    ]
    last = route.legs[-1]
    assert (last.start_s_m, last.end_s_m) == pytest.approx((14.0, 7.0), abs=0.02)
    assert arrives_deg(planner, route, math.pi) < 1.0
    assert leaves_deg(planner, route, 0.0) < 1.0
    assert route.distance_m == pytest.approx(15.0 + 4.0 + 7.0, abs=0.05)
    assert route.transfers == 2 and route.turnarounds == ()
    # a robot alone takes the short way in, from the west end, arriving eastward
    alone = planner.plan("ward-1", "radiology-2", mode="any")
    assert alone.distance_m == pytest.approx(1.0 + 4.0 + 7.0, abs=0.05)
    assert alone.legs[-1].direction == 1
    # radiology-1 on the same lane faces east: in from the west end
    east = planner.plan("ward-1", "radiology-1", mode="towing")
    assert [(leg.lane_id, leg.direction) for leg in east.legs][-1] == ("red-radiology", 1)
    assert east.distance_m == pytest.approx(1.0 + 4.0 + 10.0, abs=0.05)


def test_a_destination_whose_approach_end_is_disconnected_is_refused_naming_it() -> None:
    with pytest.raises(RouteError) as err:
        RoutePlanner(maps.radiology_loop(east_link=False)).plan(
            "ward-1", "radiology-2", mode="towing"
        )
    assert err.value.reason == (
        "radiology-2 faces west along lane 'red-radiology'; no towing route arrives travelling "
        "west (the lane's east end, 7.0 m behind the station, meets no other lane)"
    )
    assert err.value.at == "goal"


def test_a_pickup_whose_chair_faces_away_from_the_only_route_is_refused() -> None:
    planner = RoutePlanner(maps.radiology_loop(east_link=False))
    with pytest.raises(RouteError) as err:
        planner.plan("ward-2", "radiology-2", mode="towing")
    assert err.value.reason == (
        "ward-2's chair faces east along lane 'red-radiology'; no towing route leaves it "
        "travelling east (the lane's east end, 5.0 m ahead, meets no other lane)"
    )
    assert err.value.at == "start"
    # alone, the robot would just drive the 2 m west
    assert planner.plan("ward-2", "radiology-2", mode="any").distance_m == pytest.approx(2.0)


def test_only_the_combination_of_both_ways_can_be_what_fails() -> None:
    # ward-2 can leave east and radiology-2 be reached westward, but not on one route:
    # east of ward-2 the loop runs clockwise, back onto red at its west end, eastward
    with pytest.raises(RouteError) as err:
        RoutePlanner(maps.radiology_loop()).plan("ward-2", "radiology-2", mode="towing")
    assert err.value.reason == (
        "no towing route leaves ward-2 travelling east and arrives at radiology-2 travelling "
        "west without turning the patient around on a tape, and no marked turn-around area "
        "lies on the way"
    )


def test_can_tow_answers_for_either_way_the_stations_could_face() -> None:
    # red is drawn west to east: +1 is east. ward-2 (x=12) west of radiology-2 (x=10)
    # arrives heading west; leaving east it meets red's dead east end
    planner = RoutePlanner(maps.radiology_loop(east_link=False))
    ways = {
        (d, e)
        for d in (1, -1)
        for e in (1, -1)
        if planner.can_tow("ward-2", "radiology-2", leaving=d, arriving=e)
    }
    assert ways == {(-1, -1)}


def test_two_quarter_pivots_at_a_crossing_never_add_up_to_a_u_turn() -> None:
    # P faces east, D (behind it) west: red east, left onto green, left again onto red
    # westward would turn the patient around at the crossing
    planner = RoutePlanner(maps.crossing())
    with pytest.raises(RouteError) as err:
        planner.plan("P", "D", mode="towing")
    assert err.value.reason == (
        "P's chair faces east along lane 'red'; no towing route leaves it travelling east "
        "(every route that way would need a U-turn with the patient on board)"
    )
    assert planner.plan("P", "D", mode="any").distance_m == pytest.approx(2.0)


def test_a_marked_turnaround_reverses_the_chair_where_no_direct_approach_exists() -> None:
    hospital = maps.radiology_loop(east_link=False, turnaround_x=15.5)
    planner = RoutePlanner(hospital)
    route = planner.plan("ward-1", "radiology-2", mode="towing")
    assert [(leg.lane_id, leg.direction) for leg in route.legs] == [
        ("blue-main", 1),
        ("green-west", 1),
        ("red-radiology", 1),
        ("red-radiology", -1),
    ]
    (turn,) = route.turnarounds
    assert (turn.lane_id, turn.area) == ("red-radiology", 0)
    assert turn.xy == pytest.approx((15.5, 2.0), abs=0.01)
    assert route.legs[2].end_s_m == route.legs[3].start_s_m == pytest.approx(12.5, abs=0.01)
    assert arrives_deg(planner, route, math.pi) < 1.0
    assert route.distance_m == pytest.approx(1.0 + 4.0 + 12.5 + 5.5, abs=0.05)
    assert route.eta_s(0.5) == pytest.approx(23.0 / 0.5 + 2 * 2.0 + TURNAROUND_TIME_S, abs=0.1)
    assert_tows_forward(planner, hospital, route, "ward-1", "radiology-2")
    # the chair facing the dead end turns there too
    out = planner.plan("ward-2", "radiology-2", mode="towing")
    assert [leg.direction for leg in out.legs] == [1, -1] and len(out.turnarounds) == 1


def test_a_turnaround_is_taken_only_when_no_route_goes_without_one() -> None:
    # with the east link, 26 m round the loop beats 23 m with a half turn on the spot
    route = RoutePlanner(maps.radiology_loop(turnaround_x=15.5)).plan(
        "ward-1", "radiology-2", mode="towing"
    )
    assert route.turnarounds == ()
    assert route.distance_m == pytest.approx(26.0, abs=0.05)


def test_the_order_carries_a_turnaround_as_a_pivot_between_two_edges_of_one_lane() -> None:
    hospital = maps.radiology_loop(east_link=False, turnaround_x=15.5)
    planner = RoutePlanner(hospital)
    order = ride_order(
        "ride-1",
        hospital=hospital,
        to_pickup=planner.plan("ward-1", "ward-2", mode="any"),
        pickup="ward-2",
        towing=planner.plan("ward-2", "radiology-2", mode="towing"),
        destination="radiology-2",
    )
    towing = [e for e in order.edges if e.drive_mode == "towing"]
    assert [(e.lane_id, e.direction) for e in towing] == [
        ("red-radiology", 1),
        ("red-radiology", -1),
    ]
    node = next(n for n in order.nodes if n.node_id == towing[0].end_node_id)
    assert node.kind == "transfer"
    assert (node.position.x_m, node.position.y_m) == pytest.approx((15.5, 2.0), abs=0.01)


def test_a_resumed_tow_sets_off_the_way_the_chair_faces() -> None:
    planner = RoutePlanner(maps.radiology_loop())
    # on red at x = 8 facing west: radiology-2 (x = 10, facing west) is behind; go round
    route = planner.plan_from_pose(8.0, 2.0, "radiology-2", mode="towing", yaw_rad=math.pi)
    assert [(leg.lane_id, leg.direction) for leg in route.legs] == [
        ("red-radiology", -1),
        ("green-west", -1),
        ("blue-main", 1),
        ("green-east", 1),
        ("red-radiology", -1),
    ]
    assert route.distance_m == pytest.approx(5.0 + 4.0 + 14.0 + 4.0 + 7.0, abs=0.05)
    # facing east, every way round arrives eastward
    with pytest.raises(RouteError) as err:
        planner.plan_from_pose(8.0, 2.0, "radiology-2", mode="towing", yaw_rad=0.0)
    assert err.value.reason == (
        "radiology-2 faces west along lane 'red-radiology'; no towing route from position "
        "(8.00, 2.00) arrives travelling west"
    )
