"""Routing on the maps the project ships: maps/demo_hospital.yaml and maps/test_courses.yaml."""

from __future__ import annotations

import math

import numpy as np
import pytest
from route_checks import assert_tows_forward

from maps import MAPS_DIR as MAPS
from protocol.geometry import project_onto_polyline
from protocol.hospital_map import HospitalMap, load_map
from routing import Route, RouteError, RoutePlanner

REACH_M = 0.15 + 0.011  # side-by-side threshold plus the 1 cm sampling


@pytest.fixture(scope="module")
def demo() -> tuple[HospitalMap, RoutePlanner]:
    hospital = load_map(MAPS / "demo_hospital.yaml")
    return hospital, RoutePlanner(hospital)


def _names(hospital: HospitalMap, kind: str) -> list[str]:
    return [s.name for s in hospital.stations if s.kind == kind]


def _assert_connected(route: Route, hospital: HospitalMap, start: str, goal: str) -> None:
    a, b = hospital.station(start).pose, hospital.station(goal).pose
    if not route.legs:
        assert start == goal
        return
    assert math.dist(route.legs[0].start_xy, (a.x, a.y)) <= REACH_M
    assert math.dist(route.legs[-1].end_xy, (b.x, b.y)) <= REACH_M
    for leg, nxt in zip(route.legs, route.legs[1:], strict=False):
        assert math.dist(leg.end_xy, nxt.start_xy) <= REACH_M, f"{leg.lane_id} -> {nxt.lane_id}"
    hops = sum(
        math.dist(x.end_xy, y.start_xy) for x, y in zip(route.legs, route.legs[1:], strict=False)
    )
    driven = sum(leg.distance_m for leg in route.legs)
    assert route.distance_m == pytest.approx(driven + hops, abs=0.2)


def test_every_pickup_reaches_every_destination_when_towing(
    demo: tuple[HospitalMap, RoutePlanner],
) -> None:
    hospital, planner = demo
    pickups, destinations = _names(hospital, "pickup"), _names(hospital, "destination")
    assert len(pickups) >= 3 and len(destinations) >= 3
    for pickup in pickups:
        for destination in destinations:
            route = planner.plan(pickup, destination, mode="towing")
            _assert_connected(route, hospital, pickup, destination)
            assert_tows_forward(planner, hospital, route, pickup, destination)
            assert route.turnarounds == ()  # the demo map marks none
            # Towing never trades a lane change for distance: no route has fewer transfers.
            alone = planner.plan(pickup, destination, mode="any")
            assert route.transfers <= alone.transfers


@pytest.mark.slow
def test_no_towing_route_between_any_two_stations_turns_the_patient_around(
    demo: tuple[HospitalMap, RoutePlanner],
) -> None:
    """Over every ordered pair of the demo map's stations (33 x 32): each towing route
    found leaves along its start's yaw, arrives along its goal's, pivots at most 100 deg
    at a hand-over and never runs back along the lane it came on; each refusal says why."""
    hospital, planner = demo
    names = [s.name for s in hospital.stations]
    routed = 0
    for start in names:
        for goal in names:
            if start == goal:
                continue
            try:
                route = planner.plan(start, goal, mode="towing")
            except RouteError as err:
                assert "faces" in err.reason or "the patient around" in err.reason, err.reason
                continue
            routed += 1
            assert_tows_forward(planner, hospital, route, start, goal)
    assert routed >= 20 * 6  # every pickup -> destination pair at least


def test_every_station_reaches_every_charger(demo: tuple[HospitalMap, RoutePlanner]) -> None:
    hospital, planner = demo
    chargers = _names(hospital, "charger")
    assert chargers
    for station in hospital.stations:
        for charger in chargers:
            _assert_connected(
                planner.plan(station.name, charger, mode="any"), hospital, station.name, charger
            )
        # "any" mode ranks by D + 5 m per transfer, so the nearest is the cheapest by that.
        nearest, route = planner.plan_to_nearest(station.name, kind="charger", mode="any")
        costs = {c: planner.plan(station.name, c, mode="any") for c in chargers}
        best = min(r.distance_m + 5.0 * r.transfers for r in costs.values())
        assert route.distance_m + 5.0 * route.transfers == pytest.approx(best, abs=0.05), nearest
        assert costs[nearest].distance_m == pytest.approx(route.distance_m, abs=1e-9)


def test_a_robot_anywhere_on_a_lane_can_reach_a_pickup(
    demo: tuple[HospitalMap, RoutePlanner],
) -> None:
    hospital, planner = demo
    pickup = _names(hospital, "pickup")[0]
    for lane in hospital.lanes:
        mid = lane.centreline[len(lane.centreline) // 2]
        x, y = float(mid[0]) + 0.05, float(mid[1])
        route = planner.plan_from_pose(x, y, pickup, mode="any")
        assert math.dist(route.legs[0].start_xy, (x, y)) <= 0.05 + REACH_M


def test_each_course_follows_its_own_lane() -> None:
    hospital = load_map(MAPS / "test_courses.yaml")
    planner = RoutePlanner(hospital)
    assert hospital.courses
    for course in hospital.courses:
        route = planner.plan(course.start, course.end, mode="towing")
        assert route.transfers == 0, course.name
        assert [leg.lane_id for leg in route.legs] == [course.lane]
        lane = hospital.lane(course.lane)
        s = [
            project_onto_polyline(lane.centreline, np.array([st.pose.x, st.pose.y]))[1]
            for st in (hospital.station(course.start), hospital.station(course.end))
        ]
        assert route.distance_m == pytest.approx(abs(s[1] - s[0]), abs=0.01)
