"""Orders built from planned routes: node/edge chain, actions, geometry."""

from __future__ import annotations

import math
from typing import Any

import pytest

from protocol.agent_link import encode_message, parse_message
from protocol.hospital_map import HospitalMap, parse_map
from routing import plan_route, plan_route_from_pose
from routing.orders import charge_order, ride_order


def _map(
    lanes: list[tuple[str, list[list[float]]]], stations: list[tuple[Any, ...]]
) -> HospitalMap:
    return parse_map(
        {
            "format_version": 1,
            "name": "orders",
            "floor": {"size_m": [20, 10]},
            "lanes": [{"id": i, "color": i, "rgb": [200, 0, 0], "path": p} for i, p in lanes],
            "stations": [
                {"name": n, "kind": k, "lane": lane, "pose": {"x": x, "y": y, "yaw_rad": yaw}}
                for n, k, lane, x, y, yaw in stations
            ],
        }
    )


def u_with_shortcut() -> HospitalMap:
    """Green U from S (1, 2) round to G (19, 2); red cuts across at y = 3."""
    return _map(
        [("green", [[1, 1], [1, 9], [19, 9], [19, 1]]), ("red", [[1, 3], [19, 3]])],
        [
            ("S", "pickup", "green", 1, 2, math.pi / 2),
            ("G", "destination", "green", 19, 2, -math.pi / 2),
        ],
    )


def bundle() -> HospitalMap:
    """Red along y = 2; blue 0.10 m beside it from x = 5, then north to B."""
    return _map(
        [("red", [[1, 2], [15, 2]]), ("blue", [[5, 2.1], [15, 2.1], [15, 8]])],
        [("A", "pickup", "red", 2, 2, 0.0), ("B", "destination", "blue", 15, 7, math.pi / 2)],
    )


def corridor_with_charger() -> HospitalMap:
    return _map(
        [("south", [[1, 2], [19, 2]])],
        [("S", "pickup", "south", 3, 2, 0.0), ("Charger South", "charger", "south", 18, 2, 0.0)],
    )


def test_a_ride_order_drives_alone_docks_tows_and_undocks() -> None:
    hospital = u_with_shortcut()
    to_pickup = plan_route_from_pose(hospital, 10.0, 3.05, "S", mode="any")
    towing = plan_route(hospital, "S", "G", mode="towing")
    order = ride_order(
        "ride-7",
        hospital=hospital,
        to_pickup=to_pickup,
        pickup="S",
        towing=towing,
        destination="G",
        wheelchair_model="standard",
    )
    assert [n.kind for n in order.nodes] == ["start", "transfer", "station", "station"]
    assert [n.station for n in order.nodes] == [None, None, "S", "G"]
    assert [[a.action_type for a in n.actions] for n in order.nodes] == [
        [],
        [],
        ["dock"],
        ["undock"],
    ]
    assert order.nodes[2].actions[0].wheelchair_model == "standard"
    assert [e.drive_mode for e in order.edges] == ["standalone", "standalone", "towing"]
    assert [e.color for e in order.edges] == ["red", "green", "green"]
    # Station nodes carry the docking pose; the towing edge is green's whole U (32 m).
    assert order.nodes[2].position.yaw_rad == pytest.approx(math.pi / 2)
    assert order.edges[2].distance_m == pytest.approx(32.0, abs=0.02)
    for edge, leg in zip(order.edges, [*to_pickup.legs, *towing.legs], strict=True):
        assert edge.trajectory[0] == pytest.approx(leg.start_xy, abs=0.001)
        assert edge.trajectory[-1] == pytest.approx(leg.end_xy, abs=0.001)
        steps = [
            math.dist(a, b) for a, b in zip(edge.trajectory, edge.trajectory[1:], strict=False)
        ]
        assert max(steps) <= 0.25 + 1e-6
        assert sum(steps) == pytest.approx(edge.distance_m, abs=0.01)  # corners cut by < 1 cm
    assert parse_message(encode_message(order)) == order


def test_a_robot_already_at_the_pickup_gets_a_station_start_node() -> None:
    hospital = bundle()
    at_pickup = plan_route_from_pose(hospital, 2.0, 2.0, "A", mode="any")
    assert at_pickup.legs == ()
    order = ride_order(
        "ride-8",
        hospital=hospital,
        to_pickup=at_pickup,
        pickup="A",
        towing=plan_route(hospital, "A", "B", mode="towing"),
        destination="B",
    )
    assert [n.kind for n in order.nodes] == ["station", "transfer", "station"]
    assert [a.action_type for a in order.nodes[0].actions] == ["dock"]
    assert [e.color for e in order.edges] == ["red", "blue"]
    assert all(e.drive_mode == "towing" for e in order.edges)


def test_a_charge_order_ends_with_charge() -> None:
    hospital = corridor_with_charger()
    route = plan_route(hospital, "S", "Charger South", mode="any")
    order = charge_order("charge-1", hospital=hospital, route=route, charger="Charger South")
    assert [n.kind for n in order.nodes] == ["start", "station"]
    assert [a.action_type for a in order.nodes[-1].actions] == ["charge"]
    assert order.nodes[-1].position.x_m == pytest.approx(18.0)
    assert order.edges[0].distance_m == pytest.approx(15.0, abs=0.01)
