"""Orders built for rides, and reading the agent's progress back as a ride phase."""

from __future__ import annotations

import math

import pytest

from protocol.hospital_map import HospitalMap
from protocol.states import RideStatus
from server.domain.errors import RouteUnavailable
from server.services.floor_plan import FloorPlan
from server.services.order_tracking import (
    arrival_phase,
    charge_order,
    order_marks,
    ride_order,
    ride_phase,
    towing_resume_order,
)

R = RideStatus


def _floor(ward: HospitalMap) -> FloorPlan:
    return FloorPlan(ward, transfer_cost_m=5.0)


def test_a_ride_order_drives_to_the_pickup_docks_tows_and_undocks(ward: HospitalMap) -> None:
    floor = _floor(ward)
    order = ride_order(
        ward,
        order_id="ride-1-abc",
        to_pickup=floor.route_from_pose(12.0, 2.0, "Lobby", mode="any"),
        towing=floor.route("Lobby", "Ward A", mode="towing"),
        wheelchair_model="bariatric-22",
    )
    marks = order_marks(order)
    dock = order.nodes[marks.dock_index]
    undock = order.nodes[marks.undock_index]
    assert (dock.station, undock.station) == ("Lobby", "Ward A")
    assert dock.actions[0].wheelchair_model == "bariatric-22"
    modes = [e.drive_mode for e in order.edges]
    assert modes == ["standalone"] * marks.dock_index + ["towing"] * (len(modes) - marks.dock_index)
    # blue 12 -> 2 alone (10 m), then blue 2 -> 10 and green up to 7.5 towing (13.5 m)
    assert sum(e.distance_m for e in order.edges) == 10.0 + 13.5


def test_the_reported_node_index_maps_to_the_ride_phase(ward: HospitalMap) -> None:
    floor = _floor(ward)
    order = ride_order(
        ward,
        order_id="ride-2-abc",
        to_pickup=floor.route_from_pose(12.0, 2.0, "Lobby", mode="any"),
        towing=floor.route("Lobby", "Ward A", mode="towing"),
        wheelchair_model=None,
    )
    marks = order_marks(order)
    assert ride_phase(marks, 0, mode="standalone") is R.TO_PICKUP
    assert ride_phase(marks, marks.dock_index, mode="docking") is R.DOCKING
    assert ride_phase(marks, marks.dock_index, mode="towing") is R.TOWING
    assert ride_phase(marks, marks.dock_index + 1, mode="towing") is R.TOWING
    assert ride_phase(marks, marks.undock_index, mode="towing") is R.UNDOCKING
    assert ride_phase(marks, None, mode=None) is None
    assert arrival_phase(marks, order.nodes[marks.dock_index].node_id) is R.DOCKING
    assert arrival_phase(marks, order.nodes[marks.undock_index].node_id) is R.UNDOCKING
    assert arrival_phase(marks, "no-such-node") is None


def test_a_resumed_towing_order_has_no_dock_and_reads_as_towing(ward: HospitalMap) -> None:
    floor = _floor(ward)
    order = towing_resume_order(
        ward, order_id="ride-3-abc", towing=floor.route_from_pose(6.0, 2.0, "Ward A", mode="towing")
    )
    marks = order_marks(order)
    assert marks.dock_index == -1 and order.nodes[marks.undock_index].station == "Ward A"
    assert ride_phase(marks, 0, mode="towing") is R.TOWING
    assert {e.drive_mode for e in order.edges} == {"towing"}


def test_a_charge_order_ends_with_a_charge_action_at_the_charger(ward: HospitalMap) -> None:
    floor = _floor(ward)
    order = charge_order(
        ward,
        order_id="charge-r1-abc",
        route=floor.route_from_pose(12.0, 2.0, "Charger 2", mode="any"),
    )
    assert order.nodes[-1].station == "Charger 2"
    assert [a.action_type for a in order.nodes[-1].actions] == ["charge"]


def test_a_resumed_tow_sets_off_the_way_the_robot_faces(ward: HospitalMap) -> None:
    """Towing from a pose, the robot's heading decides the way: facing west at x = 12 on
    the blue corridor it reaches Ward A by the junction at x = 10; facing east it cannot
    (the corridor ends at x = 19 and nobody pivots a towed patient on a tape)."""
    floor = _floor(ward)
    west = floor.route_from_pose(12.0, 2.0, "Ward A", mode="towing", yaw_rad=math.pi)
    assert [(leg.lane_id, leg.direction) for leg in west.legs] == [
        ("blue-main", -1),
        ("green-ward", 1),
    ]
    assert west.distance_m == pytest.approx(2.0 + 5.5)
    with pytest.raises(RouteUnavailable) as refused:
        floor.route_from_pose(12.0, 2.0, "Ward A", mode="towing", yaw_rad=0.1)
    assert refused.value.reason == (
        "Ward A faces north along lane 'green-ward'; no towing route from position "
        "(12.00, 2.00) arrives travelling north"
    )
