"""The floor cut into traffic resources: tapes covered end to end, slots at stations,
side-by-side tapes sharing one resource and one direction frame."""

from __future__ import annotations

import itertools
import math

import pytest
from traffic_maps import corridor_with_spurs

from maps import DEMO_HOSPITAL
from maps.generate import generate_map
from protocol.hospital_map import HospitalMap, load_map, parse_map
from routing import planner_for
from routing.orientation import orient_for_towing
from routing.traffic import ResourceMap, resources_for


@pytest.fixture(scope="module")
def demo() -> HospitalMap:
    return load_map(DEMO_HOSPITAL)


@pytest.fixture(scope="module")
def generated() -> HospitalMap:
    return parse_map(generate_map(3, orient=orient_for_towing), "seed-3")


def _covers_every_tape(hospital: HospitalMap, rm: ResourceMap) -> None:
    for lane in hospital.lanes:
        pieces = rm.pieces[lane.id]
        assert pieces[0].s_start_m == 0.0, lane.id
        assert math.isclose(pieces[-1].s_end_m, rm.geometry[lane.id].length_m), lane.id
        for a, b in itertools.pairwise(pieces):
            assert a.s_end_m == b.s_start_m, (lane.id, a, b)
            assert b.s_end_m - b.s_start_m > 0.0


def _slots_hold_their_stations(hospital: HospitalMap, rm: ResourceMap) -> None:
    graph = planner_for(hospital).graph
    for st in hospital.stations:
        lane, s = graph.station_at[st.name]
        res = rm.resources[rm.at(lane, s)]
        assert res.kind == "slot", st.name
        assert st.name in res.stations
        assert rm.at_xy(st.pose.x, st.pose.y) == res.id


@pytest.mark.parametrize("which", ["demo", "generated"])
def test_every_tape_is_cut_end_to_end_and_every_station_has_its_slot(
    which: str, request: pytest.FixtureRequest
) -> None:
    hospital: HospitalMap = request.getfixturevalue(which)
    rm = resources_for(hospital)
    _covers_every_tape(hospital, rm)
    _slots_hold_their_stations(hospital, rm)
    kinds = {r.kind for r in rm.resources.values()}
    assert {"segment", "slot", "junction"} <= kinds, which


def test_the_three_lobby_tapes_side_by_side_are_one_resource_driven_one_way(
    demo: HospitalMap,
) -> None:
    rm = resources_for(demo)
    # red x = 6.1, blue 6.0, yellow 5.9, all running north from y = 2 (s = y - 2)
    at = {lane: rm.at(lane, 1.0) for lane in ("red-radiology", "blue-lab", "yellow-cardiology")}
    assert len(set(at.values())) == 1, at
    north = {rm.steps(lane, 0.5, 1.5, 1)[0].direction for lane in at}
    assert len(north) == 1
    south = {rm.steps(lane, 1.5, 0.5, -1)[0].direction for lane in at}
    assert south == {-next(iter(north))}


def test_a_routes_steps_follow_each_leg_from_start_to_end(demo: HospitalMap) -> None:
    rm = resources_for(demo)
    route = planner_for(demo).plan("ward-a-1", "radiology-1", mode="towing")
    for leg in route.legs:
        steps = rm.steps(leg.lane_id, leg.start_s_m, leg.end_s_m, leg.direction)
        assert steps[0].enter_m == 0.0
        assert math.isclose(steps[-1].exit_m, leg.distance_m, abs_tol=0.01)
        for a, b in itertools.pairwise(steps):
            assert math.isclose(a.exit_m, b.enter_m, abs_tol=1e-9)
            assert a.resource != b.resource
    last = route.legs[-1]
    assert rm.steps(last.lane_id, last.start_s_m, last.end_s_m, last.direction)[-1].resource == (
        "slot:radiology-1"
    )


def test_a_tee_is_a_junction_between_corridors_of_one_direction_frame() -> None:
    hospital = corridor_with_spurs()
    rm = resources_for(hospital)
    tee = rm.resources[rm.at("main", 5.0 - 1.0)]
    assert tee.kind == "junction"
    assert rm.at("spur-w", 0.1) == tee.id
    middle = rm.resources[rm.at("main", 9.0)]
    assert middle.kind == "segment"
    assert rm.corridor_members(middle.corridor) == [middle.id]
    east = rm.steps("main", 5.0, 13.0, 1)
    west = rm.steps("main", 13.0, 5.0, -1)
    assert [s.resource for s in east] == [s.resource for s in reversed(west)]
    assert {s.direction for s in east} == {1} and {s.direction for s in west} == {-1}
