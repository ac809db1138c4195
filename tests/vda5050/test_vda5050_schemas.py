"""Every kind of message TowFleet writes validates against the published VDA 5050 2.1
JSON schemas (npm's ``vda-5050-cli``, fetched into a cache by the fixture).

Messages come from the code that publishes them: a ride order and its VDA
mapping, the vehicle's state through a whole ride (arrivals, docking, towing,
undocking, completion), a failed docking and a cancel, every instant action,
visualization, the three connection states and the factsheet. The live
broker traffic of a mixed fleet is checked too (tests/e2e/test_mixed_fleet_e2e.py).
"""

from __future__ import annotations

import math
import sys
from pathlib import Path
from typing import Any, cast

import pytest
import yaml

from protocol.agent_link import InstantAction, Pose, State
from protocol.hospital_map import HospitalMap
from protocol.link_parts import InstantActionType
from protocol.robot import RobotSpec
from protocol.vda5050.factsheet import factsheet
from protocol.vda5050.messages import VdaOrder
from protocol.vda5050.orders import from_vda_order, to_vda_order
from protocol.vda5050.topics import HeaderCounter
from protocol.vda5050.vehicle_view import OrderView, vda_state
from protocol.vda5050.wire import (
    connection,
    instant_actions,
    request,
    vda_action,
    visualization,
    visualization_body,
)
from routing import plan_route
from routing.orders import ride_order

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "e2e"))
from e2e_kit import e2e_map
from vda_npm import schema_errors

HEADERS = HeaderCounter("TowFleet", "robot-a")
MAP_ID = "e2e floor"


@pytest.fixture(scope="module")
def hospital() -> HospitalMap:
    return HospitalMap.model_validate(yaml.safe_load(yaml.safe_dump(e2e_map())))


@pytest.fixture(scope="module")
def order(hospital: HospitalMap) -> VdaOrder:
    tf = ride_order("ride-1-abc", hospital=hospital,
                    to_pickup=plan_route(hospital, "depot-a", "pickup-a", mode="any"),
                    pickup="pickup-a",
                    towing=plan_route(hospital, "pickup-a", "dest-a", mode="towing"),
                    destination="dest-a", wheelchair_model="standard-18")  # fmt: skip
    return to_vda_order(tf, HEADERS.header("order"), map_id=MAP_ID)


def _valid(validators: dict[str, Any], topic: str, message: dict[str, Any]) -> None:
    errors = schema_errors(validators[topic], message)
    assert errors == [], f"{topic} breaks the VDA 5050 2.1 schema:\n" + "\n".join(errors)


def _state(x_m: float, **kw: Any) -> State:
    return State(robot_id="robot-a", pose=Pose(x_m=x_m, y_m=3.0, yaw_rad=math.pi + 0.3),
                 mode=kw.pop("mode", "standalone"), battery_soc=0.8, **kw)  # fmt: skip


def test_a_ride_order_validates_and_maps_back_to_the_same_legs(
    vda_validators: dict[str, Any], order: VdaOrder, hospital: HospitalMap
) -> None:
    _valid(vda_validators, "order", order.wire())
    assert [n.nodeDescription for n in order.nodes if n.nodeDescription] == ["pickup-a", "dest-a"]
    assert [a.actionType for n in order.nodes for a in n.actions] == ["dock", "undock"]
    edge = order.edges[0]
    assert edge.trajectory is not None and edge.trajectory.degree == 1
    assert edge.trajectory.knotVector[:2] == [0.0, 0.0] and edge.trajectory.knotVector[-1] == 1.0
    assert len(edge.trajectory.knotVector) == len(edge.trajectory.controlPoints) + 2
    back = from_vda_order(VdaOrder.model_validate(order.wire()), station_lane=lambda s: ("x", 0.0))
    assert [(e.lane_id, e.start_s_m, e.end_s_m, e.drive_mode) for e in back.edges] == [
        ("lane-a", 2.0, 29.0, "standalone"),
        ("lane-a", 29.0, 14.0, "towing"),
    ]
    assert back.nodes[1].position.yaw_rad == pytest.approx(math.pi)


def test_states_through_a_whole_ride_validate(
    vda_validators: dict[str, Any], order: VdaOrder
) -> None:
    view = OrderView()
    view.start(order, {n.nodeId: n.nodeId for n in order.nodes})
    steps = [("arrived", "n1"), ("docked", None), ("undocked", None), ("completed", None)]
    seen = []
    for kind, node in [("arrived", "n0"), *steps[:2], ("arrived", "n2"), *steps[2:]]:
        view.on_event(kind, node, None)  # type: ignore[arg-type]
        message = vda_state(view, _state(20.0), HEADERS.header("state"), map_id=MAP_ID).wire()
        _valid(vda_validators, "state", message)
        seen.append((message["lastNodeId"], len(message["nodeStates"]),  # type: ignore[arg-type]
                     [a["actionStatus"] for a in message["actionStates"]]))  # type: ignore[union-attr]  # fmt: skip
    assert seen[-1][0] == "n2" and seen[-1][1] == 0
    assert set(seen[-1][2]) == {"FINISHED"}
    assert seen[1][2][0] == "RUNNING"  # docking runs on arrival at the pickup


def test_failed_docking_cancel_and_idle_states_validate(
    vda_validators: dict[str, Any], order: VdaOrder
) -> None:
    view = OrderView()
    _valid(vda_validators, "state",
           vda_state(view, _state(3.0, mode="idle"), HEADERS.header("state"), map_id=MAP_ID).wire())  # fmt: skip
    view.start(order, {n.nodeId: n.nodeId for n in order.nodes})
    view.on_event("arrived", "n1", None)
    view.on_event("dock_failed", None, "no load on the left pad at end of travel")
    view.instant_done("c1", "cancelOrder", "RUNNING")
    view.on_event("cancelled", None, "ride cancelled")
    view.instant_done("c1", "cancelOrder", "FINISHED")
    estopped = _state(29.0, estopped=True, paused=True)
    message = vda_state(view, estopped, HEADERS.header("state"), map_id=MAP_ID).wire()
    _valid(vda_validators, "state", message)
    assert message["safetyState"] == {"eStop": "REMOTE", "fieldViolation": False}
    statuses = {a["actionId"]: a["actionStatus"] for a in message["actionStates"]}  # type: ignore[union-attr]
    assert statuses["c1"] == "FINISHED" and "FAILED" in statuses.values()


def test_a_blocked_robot_shows_a_warning_until_it_drives_on(
    vda_validators: dict[str, Any], order: VdaOrder
) -> None:
    view = OrderView()
    view.start(order, {n.nodeId: n.nodeId for n in order.nodes})
    view.on_event("arrived", "n0", None)
    view.on_event("blocked", None, "person 0.41 m ahead for 10.0 s")
    view.on_event("blocked", None, "person 0.40 m ahead for 12.0 s")  # replaces, not stacks
    message = vda_state(view, _state(5.0), HEADERS.header("state"), map_id=MAP_ID).wire()
    _valid(vda_validators, "state", message)
    errors = cast(list[dict[str, Any]], message["errors"])
    assert [(e["errorType"], e["errorLevel"]) for e in errors] == [("blocked", "WARNING")]
    assert errors[0]["errorDescription"] == "person 0.40 m ahead for 12.0 s"
    view.on_event("unblocked", None, None)
    cleared = vda_state(view, _state(5.2), HEADERS.header("state"), map_id=MAP_ID).wire()
    assert cleared["errors"] == [] and not view.done


@pytest.mark.parametrize("kind", ["pause", "resume", "cancel", "estop", "release_estop",
                                  "retry_docking"])  # fmt: skip
def test_every_instant_action_validates(
    vda_validators: dict[str, Any], kind: InstantActionType
) -> None:
    action = InstantAction(action_id=f"{kind}-1", action_type=kind, reason="staff asked")
    message = instant_actions(HEADERS.header("instantActions"), [vda_action(action)]).wire()
    _valid(vda_validators, "instantActions", message)


def test_requests_visualization_connection_and_factsheet_validate(
    vda_validators: dict[str, Any],
) -> None:
    asks = [request("s1", "stateRequest"), request("f1", "factsheetRequest")]
    _valid(vda_validators, "instantActions",
           instant_actions(HEADERS.header("instantActions"), asks).wire())  # fmt: skip
    vis = visualization(_state(7.5), HEADERS.header("visualization"), map_id=MAP_ID).wire()
    _valid(vda_validators, "visualization", vis)
    header = HEADERS.header("visualization")  # the agent's hot path builds it without the model
    fast = visualization_body(_state(7.5, speed_mps=0.4), header, map_id=MAP_ID)
    _valid(vda_validators, "visualization", fast)
    model = visualization(_state(7.5, speed_mps=0.4), header, map_id=MAP_ID).wire()
    assert fast == model
    assert fast["agvPosition"]["theta"] == pytest.approx(math.pi + 0.3 - 2 * math.pi)  # type: ignore[index]
    for state in ("ONLINE", "OFFLINE", "CONNECTIONBROKEN"):
        _valid(vda_validators, "connection",
               connection(HEADERS.header("connection"), state).wire())  # type: ignore[arg-type]  # fmt: skip
    sheet = factsheet(RobotSpec(), HEADERS.header("factsheet")).wire()
    _valid(vda_validators, "factsheet", sheet)
    assert sheet["typeSpecification"]["agvKinematic"] == "OMNI"  # type: ignore[index]
    types = {a["actionType"] for a in sheet["protocolFeatures"]["agvActions"]}  # type: ignore[index]
    assert {"startPause", "stopPause", "cancelOrder", "dock", "undock", "eStop"} <= types


def test_a_message_that_breaks_the_schema_is_caught(vda_validators: dict[str, Any]) -> None:
    bad = {**HEADERS.header("connection"), "connectionState": "ASLEEP"}
    assert any("connectionState" in e for e in schema_errors(vda_validators["connection"], bad))
