"""The dispatcher's reading of VDA 5050 states: events once each, in the order they happened.

States are built as a vehicle writes them (``protocol.vda5050.vehicle_view`` from the
mission's events), so the two ends of the mapping are checked against each other.
"""

from __future__ import annotations

import math
from typing import Any

import pytest
import yaml

from protocol.agent_link import Order, Pose, State
from protocol.hospital_map import HospitalMap
from protocol.vda5050.messages import VdaOrder, VdaState
from protocol.vda5050.orders import to_vda_order
from protocol.vda5050.topics import HeaderCounter
from protocol.vda5050.tracking import VehicleTracker
from protocol.vda5050.vehicle_view import OrderView, vda_state
from routing import plan_route
from routing.orders import ride_order

HEADERS = HeaderCounter("ACME", "vv-1")


@pytest.fixture(scope="module")
def order() -> Order:
    import sys
    from pathlib import Path

    sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "e2e"))
    from e2e_kit import e2e_map

    hospital = HospitalMap.model_validate(yaml.safe_load(yaml.safe_dump(e2e_map())))
    return ride_order("ride-7-aa", hospital=hospital,
                      to_pickup=plan_route(hospital, "depot-a", "pickup-a", mode="any"),
                      pickup="pickup-a",
                      towing=plan_route(hospital, "pickup-a", "dest-a", mode="towing"),
                      destination="dest-a")  # fmt: skip


def _vehicle(order: Order) -> tuple[OrderView, VdaOrder]:
    vda = to_vda_order(order, HEADERS.header("order"), map_id="m")
    view = OrderView()
    view.start(vda, {n.nodeId: n.nodeId for n in vda.nodes})
    return view, vda


def _state(view: OrderView, **kw: Any) -> VdaState:
    tf = State(robot_id="vv-1", pose=Pose(x_m=10.0, y_m=3.0, yaw_rad=3 * math.pi / 2),
               mode="standalone", battery_soc=0.7, **kw)  # fmt: skip
    return VdaState.model_validate(vda_state(view, tf, HEADERS.header("state"), map_id="m").wire())


def test_a_whole_ride_gives_each_event_once_in_order(order: Order) -> None:
    tracker, (view, _) = VehicleTracker("vv-1"), _vehicle(order)
    tracker.sent(order)
    kinds = [(e.kind, e.node_id) for e in tracker.observe(_state(view, driving=True))]
    for kind, node in (("arrived", "n1"), ("docked", None), ("arrived", "n2"), ("undocked", None)):
        view.on_event(kind, node, None)  # type: ignore[arg-type]
        kinds += [(e.kind, e.node_id) for e in tracker.observe(_state(view, driving=True))]
    view.on_event("completed", None, None)
    kinds += [(e.kind, e.node_id) for e in tracker.observe(_state(view))]
    kinds += [(e.kind, e.node_id) for e in tracker.observe(_state(view))]  # nothing new
    assert kinds == [("arrived", "n0"), ("arrived", "n1"), ("docked", "n1"), ("arrived", "n2"),
                     ("undocked", "n2"), ("completed", None)]  # fmt: skip


def test_missed_states_still_give_every_event_in_order(order: Order) -> None:
    tracker, (view, _) = VehicleTracker("vv-1"), _vehicle(order)
    tracker.sent(order)
    for kind, node in (("arrived", "n1"), ("docked", None), ("arrived", "n2"), ("undocked", None),
                       ("completed", None)):  # fmt: skip
        view.on_event(kind, node, None)  # type: ignore[arg-type]
    kinds = [e.kind for e in tracker.observe(_state(view))]
    assert kinds == ["arrived", "arrived", "docked", "arrived", "undocked", "completed"]


def test_a_failed_docking_names_its_reason_and_ends_the_order(order: Order) -> None:
    tracker, (view, _) = VehicleTracker("vv-1"), _vehicle(order)
    tracker.sent(order)
    view.on_event("arrived", "n1", None)
    view.on_event("dock_failed", None, "no load on the left pad")
    events = tracker.observe(_state(view))
    assert [e.kind for e in events] == ["arrived", "arrived", "dock_failed"]
    assert events[-1].reason == "no load on the left pad"
    assert tracker.observe(_state(view)) == []
    assert tracker.to_state(_state(view)).order_status == "failed"  # type: ignore[union-attr]


def test_our_cancel_finished_is_a_cancelled_event_not_a_docking_failure(order: Order) -> None:
    tracker, (view, _) = VehicleTracker("vv-1"), _vehicle(order)
    tracker.sent(order)
    tracker.cancel_ids.add("cancel-1")
    view.on_event("arrived", "n1", None)
    view.instant_done("cancel-1", "cancelOrder", "RUNNING")
    view.on_event("cancelled", None, "ride cancelled")
    view.instant_done("cancel-1", "cancelOrder", "FINISHED")
    assert [e.kind for e in tracker.observe(_state(view))] == ["arrived", "arrived", "cancelled"]


def test_a_refused_order_fails_with_the_vehicles_reason(order: Order) -> None:
    tracker = VehicleTracker("vv-1")
    tracker.sent(order)
    data = _state(OrderView()).wire()
    data["errors"] = [{"errorType": "noRouteError", "errorLevel": "WARNING",
                       "errorDescription": "first node of new order not within deviation range",
                       "errorReferences": [{"referenceKey": "orderId",
                                            "referenceValue": "ride-7-aa"}]}]  # fmt: skip
    state = VdaState.model_validate(data)
    (event,) = tracker.observe(state)
    assert event.kind == "order_failed" and event.order_id == "ride-7-aa"
    assert "not within deviation range" in (event.reason or "")


def test_a_pause_and_an_estop_show_in_the_towfleet_state(order: Order) -> None:
    tracker, (view, _) = VehicleTracker("vv-1"), _vehicle(order)
    tracker.sent(order)
    tf = tracker.to_state(_state(view, paused=True, estopped=True))
    assert tf is not None and tf.paused and tf.estopped and tf.order_status == "paused"
    assert tf.pose.yaw_rad == pytest.approx(-math.pi / 2)  # wrapped into the schema's bound


def test_the_protective_fields_warnings_come_back_as_its_events(order: Order) -> None:
    """The robot's blocked, emergency_stop and unblocked travel as WARNING errors (the
    standard has no events); the dispatcher reads them back, each once, with the
    obstacle and the wait that traffic management and the staff's view need."""
    tracker, (view, _) = VehicleTracker("vv-1"), _vehicle(order)
    tracker.sent(order)
    tracker.observe(_state(view, driving=True))
    view.on_event("blocked", None, "a person in the protective field", obstacle="person",
                  blocked_for_s=12.5)  # fmt: skip
    (blocked,) = tracker.observe(_state(view))
    assert (blocked.kind, blocked.order_id, blocked.obstacle, blocked.blocked_for_s) == (
        "blocked", "ride-7-aa", "person", 12.5,
    )  # fmt: skip
    assert blocked.reason == "a person in the protective field"
    assert tracker.observe(_state(view)) == []  # still blocked: nothing new
    view.on_event("emergency_stop", None, "braked hard: 0.18 m to a person")
    assert [(e.kind, e.reason) for e in tracker.observe(_state(view))] == [
        ("emergency_stop", "braked hard: 0.18 m to a person")
    ]
    view.on_event("unblocked", None, None)
    assert [e.kind for e in tracker.observe(_state(view, driving=True))] == ["unblocked"]
    assert tracker.observe(_state(view, driving=True)) == []


def test_a_blocked_warning_from_another_vehicle_maker_reads_safely(order: Order) -> None:
    tracker = VehicleTracker("vv-1")
    tracker.sent(order)
    data = _state(_vehicle(order)[0]).wire()
    data["errors"] = [{"errorType": "blocked", "errorLevel": "WARNING",
                       "errorReferences": [{"referenceKey": "obstacle", "referenceValue": "dragon"},
                                           {"referenceKey": "blockedForS",
                                            "referenceValue": "1e999"}]}]  # fmt: skip
    events = tracker.observe(VdaState.model_validate(data))
    assert [(e.kind, e.obstacle, e.blocked_for_s) for e in events][-1] == (
        "blocked", "obstacle", 0.0,
    )  # fmt: skip
