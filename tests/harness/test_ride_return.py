"""A simulated ride's return order goes to the nearest depot its robot can reach."""

from __future__ import annotations

import copy
import math

import pytest
from harness_maps import CORRIDOR

from harness.rides.runner import RideRequest, RideRunner
from protocol.hospital_map import parse_map
from routing import RouteError


def two_corridors(*, second_depot: bool = True) -> dict[str, object]:
    """The harness corridor plus a parallel, unconnected one 4 m north with its own stations."""
    doc = copy.deepcopy(CORRIDOR)
    doc["lanes"].append(  # type: ignore[attr-defined]
        {"id": "blue", "color": "blue", "rgb": [25, 90, 200], "path": [[1, 10], [23, 10]]}
    )
    north = [("ward-n", "pickup", 10.0, math.pi), ("xray-n", "destination", 5.0, math.pi)]
    if second_depot:
        north.append(("depot-n", "depot", 3.0, 0.0))
    north.append(("charger-n", "charger", 2.0, 0.0))
    for name, kind, x, yaw in north:
        doc["stations"].append(  # type: ignore[attr-defined]
            {
                "name": name,
                "kind": kind,
                "lane": "blue",
                "pose": {"x": x, "y": 10.0, "yaw_rad": yaw},
            }
        )
    return doc


def runner(doc: dict[str, object], start: str) -> RideRunner:
    hospital = parse_map(doc, source="two-corridors.yaml")
    return RideRunner(
        hospital, RideRequest(pickup="ward-n", destination="xray-n", robot_start=start)
    )


def test_return_goes_to_the_depot_on_the_robots_own_lane() -> None:
    order = runner(two_corridors(), "xray-n").return_order()
    assert order.nodes[-1].station == "depot-n"
    assert order.nodes[-1].position.lane_id == "blue"


def test_without_a_reachable_depot_the_robot_parks_at_a_charger() -> None:
    order = runner(two_corridors(second_depot=False), "xray-n").return_order()
    assert order.nodes[-1].station == "charger-n"


def test_no_home_at_all_names_the_position() -> None:
    doc = two_corridors(second_depot=False)
    doc["stations"] = [s for s in doc["stations"] if s["name"] != "charger-n"]  # type: ignore[attr-defined]
    with pytest.raises(
        RouteError, match=r"no lane connects \(5\.00, 10\.00\) to a depot or charger"
    ):
        runner(doc, "xray-n").return_order()


@pytest.mark.parametrize(
    ("stop_error_m", "delivered", "reason"),
    [
        (0.03, True, ""),
        (0.5, True, ""),
        (10.27, False, "the order ended 10.27 m from its docking pose at xray-n"),
        (None, False, "the order ended without undocking at xray-n"),
    ],
)
def test_a_chair_left_away_from_the_destination_is_not_a_delivery(
    stop_error_m: float | None, delivered: bool, reason: str
) -> None:
    ride = runner(two_corridors(), "depot-n")
    ride.report.stop_error_m = stop_error_m
    assert ride._delivered() is delivered
    assert ride.report.reason == reason
    assert (ride.report.outcome == "off_target") is not delivered
