"""Agent-link messages: round trips, version, bounds, and errors that name the field."""

from __future__ import annotations

import base64
import json
import re
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given
from hypothesis import strategies as st

from protocol.agent_link import (
    MAX_COORD_M,
    MAX_MESSAGE_BYTES,
    MAX_THUMBNAIL_BYTES,
    MAX_WAYPOINTS,
    MAX_YAW_RAD,
    MESSAGE_TYPES,
    Ack,
    Connection,
    Event,
    Heartbeat,
    Hello,
    InstantAction,
    LinkError,
    LinkMessageError,
    NodeAction,
    NodePosition,
    Order,
    OrderEdge,
    OrderNode,
    OrderProgress,
    Pose,
    State,
    Telemetry,
    encode_message,
    parse_message,
)

JPEG = b"\xff\xd8\xff\xe0" + b"\x00" * 100
PNG = b"\x89PNG\r\n\x1a\n" + b"\x00" * 100


def _node(i: int, kind: str = "transfer", **extra: Any) -> OrderNode:
    return OrderNode.model_validate(
        {
            "node_id": f"n{i}",
            "sequence_id": 2 * i,
            "kind": kind,
            "position": {"x_m": float(i), "y_m": 0.0, "lane_id": "red", "s_m": float(i)},
            **extra,
        }
    )


def _edge(i: int, **extra: Any) -> OrderEdge:
    fields: dict[str, Any] = {
        "edge_id": f"e{i}",
        "sequence_id": 2 * i + 1,
        "start_node_id": f"n{i}",
        "end_node_id": f"n{i + 1}",
        "lane_id": "red",
        "color": "red",
        "direction": 1,
        "start_s_m": float(i),
        "end_s_m": float(i + 1),
        "distance_m": 1.0,
        "drive_mode": "towing",
        "turns": [{"s_m": i + 0.5, "turn": "left"}],
        "trajectory": [(float(i), 0.0), (i + 1.0, 0.0)],
    }
    return OrderEdge.model_validate({**fields, **extra})


def sample_order() -> Order:
    dock = NodeAction(action_id="o1:a0", action_type="dock", wheelchair_model="standard")
    return Order(
        order_id="o1",
        order_update_id=2,
        nodes=[_node(0, "start"), _node(1), _node(2, "station", station="Ward A", actions=[dock])],
        edges=[_edge(0), _edge(1)],
    )


def every_message() -> list[Any]:
    pose = Pose(x_m=1.0, y_m=2.0, yaw_rad=-0.5)
    progress = OrderProgress(order_id="o1", order_update_id=2, last_node_index=1, last_node_id="n1")
    return [
        Hello(robot_id="r1", agent_version="a/1", agent_session="s1", progress=progress),
        sample_order(),
        InstantAction(action_id="x1", action_type="cancel", order_id="o1", reason="staff"),
        State(robot_id="r1", pose=pose, mode="towing", battery_soc=0.5, order_id="o1"),
        Event(
            robot_id="r1", agent_session="s1", seq=3, kind="dock_failed", reason="casters missed"
        ),
        Telemetry(
            robot_id="r1",
            waypoints=[(1.0, 2.0)],
            camera_jpeg_b64=base64.b64encode(JPEG).decode(),
            lane_mask_png_b64=base64.b64encode(PNG).decode(),
        ),
        Connection(robot_id="r1", state="offline"),
        Heartbeat(),
        Ack(agent_session="s1", up_to_seq=3),
        LinkError(code="invalid_message", field="state.pose", reason="bad"),
    ]


@pytest.mark.parametrize("message", every_message(), ids=lambda m: m.type)
def test_every_message_round_trips(message: Any) -> None:
    raw = encode_message(message)
    assert json.loads(raw)["protocol_version"] == "1.0"
    assert parse_message(raw) == message
    assert parse_message(raw.encode()) == message


def _error(raw: Any) -> LinkMessageError:
    with pytest.raises(LinkMessageError) as err:
        parse_message(raw if isinstance(raw, str) else json.dumps(raw))
    return err.value


def _state(**changes: Any) -> dict[str, Any]:
    base = json.loads(encode_message(every_message()[3]))
    base.update(changes)
    return base


def test_errors_name_the_field_and_the_value() -> None:
    err = _error(_state(battery_soc=1.5))
    assert err.field == "state.battery_soc"
    assert str(err) == "state.battery_soc: Input should be less than or equal to 1 (got 1.5)"
    err = _error(_state(pose={"x_m": 1, "y_m": 2}))
    assert str(err) == "state.pose.yaw_rad: required field is missing"
    assert _error(_state(speed="fast")).field == "state.speed"  # unknown field
    assert _error(_state(mode="flying")).field == "state.mode"


def test_nan_is_not_a_position() -> None:
    raw = encode_message(every_message()[3]).replace('"x_m":1.0', '"x_m":NaN')
    assert _error(raw).field == "state.pose.x_m"


def test_type_and_version_are_checked_first() -> None:
    assert str(_error({"type": "teleport"})).startswith(
        "type: unknown message type 'teleport' (expected one of: hello, order,"
    )
    assert str(_error({"protocol_version": "1.0"})).startswith("type: missing")
    err = _error(_state(protocol_version="2.0"))
    assert str(err) == "state.protocol_version: unsupported version '2.0'; this side speaks '1.0'"
    assert _error("[1, 2]").field == "(frame)"
    assert "not valid JSON" in _error("{nope").reason


def test_frames_and_thumbnails_are_bounded() -> None:
    assert "exceed" in _error("x" * (MAX_MESSAGE_BYTES + 1)).reason
    big = base64.b64encode(JPEG + b"\x00" * MAX_THUMBNAIL_BYTES).decode()
    telemetry = {"type": "telemetry", "protocol_version": "1.0", "robot_id": "r1"}
    err = _error({**telemetry, "camera_jpeg_b64": big})
    assert (err.field, err.reason) == (
        "telemetry.camera_jpeg_b64",
        f"JPEG thumbnail is larger than {MAX_THUMBNAIL_BYTES} bytes",
    )
    err = _error({**telemetry, "camera_jpeg_b64": base64.b64encode(PNG).decode()})
    assert err.reason == "JPEG thumbnail does not start with the JPEG signature"
    err = _error({**telemetry, "lane_mask_png_b64": "!!"})
    assert err.reason == 'PNG lane mask is not valid base64 (got "!!")'
    err = _error({**telemetry, "waypoints": [[0.0, 0.0]] * (MAX_WAYPOINTS + 1)})
    assert err.field == "telemetry.waypoints"


def test_a_robots_pose_and_speed_are_bounded_to_a_floor_and_its_physics() -> None:
    err = _error(_state(pose={"x_m": 1e308, "y_m": 2.0, "yaw_rad": 0.0}))
    assert str(err) == "state.pose.x_m: Input should be less than or equal to 10000 (got 1e+308)"
    assert _error(_state(pose={"x_m": 1.0, "y_m": -10_000.5, "yaw_rad": 0.0})).field == (
        "state.pose.y_m"
    )
    assert _error(_state(pose={"x_m": 1.0, "y_m": 2.0, "yaw_rad": 7.0})).field == (
        "state.pose.yaw_rad"
    )
    err = _error(_state(speed_mps=4.0))
    assert str(err) == "state.speed_mps: Input should be less than or equal to 3 (got 4.0)"
    assert _error(_state(edge_distance_done_m=1e12)).field == "state.edge_distance_done_m"
    assert _error(_state(last_node_index=256)).field == "state.last_node_index"
    telemetry = {"type": "telemetry", "protocol_version": "1.0", "robot_id": "r1"}
    err = _error({**telemetry, "waypoints": [[1.0, 2.0], [1e308, 0.0]]})
    assert err.field == "telemetry.waypoints[1][0]"


def test_sequence_numbers_fit_what_the_database_stores() -> None:
    event = {"type": "event", "protocol_version": "1.0", "robot_id": "r1", "agent_session": "s1"}
    largest = Event.model_validate({**event, "seq": 2**31 - 1, "kind": "completed"})
    assert parse_message(encode_message(largest)) == largest
    err = _error({**event, "seq": 2**31, "kind": "completed"})
    assert str(err) == (
        "event.seq: Input should be less than or equal to 2147483647 (got 2147483648)"
    )
    hello = {"type": "hello", "protocol_version": "1.0", "robot_id": "r1", "agent_version": "a",
             "agent_session": "s1", "last_event_seq": 2**63}  # fmt: skip
    assert _error(hello).field == "hello.last_event_seq"
    assert _error({"type": "ack", "protocol_version": "1.0", "agent_session": "s1",
                   "up_to_seq": 2**31}).field == "ack.up_to_seq"  # fmt: skip


def test_json_nested_too_deeply_is_refused_naming_the_reason() -> None:
    err = _error("[" * 20_000 + "]" * 20_000)
    assert (err.field, err.reason) == ("(frame)", "JSON nested too deeply")
    err = _error('{"type": "state", "x": ' + "[" * 20_000 + "]" * 20_000 + "}")
    assert str(err) == "(frame): JSON nested too deeply"


def test_events_that_need_a_reason_say_so() -> None:
    event = {"type": "event", "protocol_version": "1.0", "robot_id": "r1", "agent_session": "s1"}
    err = _error({**event, "seq": 1, "kind": "order_failed"})
    assert str(err) == "event.reason: a order_failed event needs a reason"
    err = _error({**event, "seq": 1, "kind": "dock_blocked"})
    assert str(err) == "event.reason: a dock_blocked event needs a reason"
    assert _error({**event, "seq": 1, "kind": "arrived"}).field == "event.node_id"
    assert _error({**event, "seq": 0, "kind": "completed"}).field == "event.seq"


def test_an_arrival_names_the_tag_that_confirmed_it() -> None:
    arrived = Event(robot_id="r1", agent_session="s1", seq=4, kind="arrived", node_id="n2",
                    station="Ward A", tag_id=17)  # fmt: skip
    assert parse_message(encode_message(arrived)) == arrived
    assert json.loads(encode_message(arrived))["tag_id"] == 17
    unconfirmed = arrived.model_copy(update={"tag_id": None})
    assert parse_message(encode_message(unconfirmed)) == unconfirmed  # dead reckoning


def test_a_tag_id_must_be_a_tag_on_an_arrival() -> None:
    event = {"type": "event", "protocol_version": "1.0", "robot_id": "r1", "agent_session": "s1",
             "seq": 1, "node_id": "n2"}  # fmt: skip
    err = _error({**event, "kind": "arrived", "tag_id": -1})
    assert (err.field, err.reason) == (
        "event.tag_id",
        "Input should be greater than or equal to 0 (got -1)",
    )
    err = _error({**event, "kind": "docked", "tag_id": 17})
    assert str(err) == "event.tag_id: only an arrived event names a tag, not a docked event"
    with pytest.raises(ValueError, match="tag_id: only an arrived event names a tag"):
        Event(robot_id="r1", agent_session="s1", seq=1, kind="completed", tag_id=3)


def test_order_edges_must_chain_the_nodes() -> None:
    good = json.loads(encode_message(sample_order()))
    broken = json.loads(json.dumps(good))
    broken["edges"][1]["start_node_id"] = "n0"
    assert str(_error(broken)) == "order.edges[1]: must run from node 'n1' to node 'n2'"
    short = json.loads(json.dumps(good))
    short["edges"].pop()
    assert str(_error(short)) == "order.edges: 3 nodes need 2 edges"
    twice = json.loads(json.dumps(good))
    twice["nodes"][1]["node_id"] = "n0"
    err = _error(twice)
    assert (err.field, err.reason) == ("order.nodes[1].node_id", "duplicate value 'n0'")


def test_edge_geometry_must_agree() -> None:
    with pytest.raises(ValueError, match=r"distance_m: 3.0 != \|end_s_m - start_s_m\| = 1.000"):
        _edge(0, distance_m=3.0)
    with pytest.raises(ValueError, match="direction: -1 disagrees"):
        _edge(0, direction=-1)
    with pytest.raises(ValueError, match="station: a station node needs its station name"):
        _node(0, "station")
    with pytest.raises(ValueError):
        NodePosition(x_m=0, y_m=0, lane_id="red", s_m=-1.0)


@given(
    x=st.floats(-MAX_COORD_M, MAX_COORD_M),
    y=st.floats(-MAX_COORD_M, MAX_COORD_M),
    yaw=st.floats(-MAX_YAW_RAD, MAX_YAW_RAD),
    soc=st.floats(0, 1),
    cte=st.floats(-10, 10),
)
def test_state_round_trip_keeps_every_number(
    x: float, y: float, yaw: float, soc: float, cte: float
) -> None:
    state = State(
        robot_id="r-9",
        pose=Pose(x_m=x, y_m=y, yaw_rad=yaw),
        mode="standalone",
        battery_soc=soc,
        cross_track_m=cte,
    )
    assert parse_message(encode_message(state)) == state


def test_every_json_example_in_the_protocol_document_is_a_valid_message() -> None:
    doc = (Path(__file__).resolve().parents[2] / "docs" / "agent-link.md").read_text()
    blocks = re.findall(r"```json\n(.*?)```", doc, flags=re.DOTALL)
    assert len(blocks) >= 10
    types = {parse_message(block).type for block in blocks}
    assert types == set(MESSAGE_TYPES)  # the document shows every message type


def test_a_blocked_event_names_its_obstacle_and_only_field_events_carry_one() -> None:
    event = {"protocol_version": "1.0", "type": "event", "robot_id": "r1", "agent_session": "s1", "seq": 1,
             "order_id": "o1", "reason": "blocked by a person 0.40 m ahead for 10 s"}  # fmt: skip
    ok = parse_message(
        json.dumps({**event, "kind": "blocked", "obstacle": "person", "blocked_for_s": 10.0})
    )
    assert isinstance(ok, Event) and ok.obstacle == "person" and ok.blocked_for_s == 10.0
    err = _error({**event, "kind": "blocked", "blocked_for_s": 10.0})
    assert str(err) == "event.obstacle: a blocked event names its obstacle and blocked_for_s"
    err = _error({**event, "kind": "docked", "obstacle": "person"})
    assert str(err) == "event.obstacle: only the protective field's events, not docked"


def test_a_field_event_may_say_where_it_saw_the_obstacle_and_no_other_event_may() -> None:
    event = {"protocol_version": "1.0", "type": "event", "robot_id": "r1", "agent_session": "s1", "seq": 1,
             "order_id": "o1", "reason": "hard stop at 0.60 m/s for a person 0.21 m ahead"}  # fmt: skip
    at = {"x_m": 5.48, "y_m": 6.02}
    ok = parse_message(
        json.dumps({**event, "kind": "emergency_stop", "obstacle": "person", "obstacle_at": at})
    )
    assert isinstance(ok, Event) and ok.obstacle_at is not None
    assert (ok.obstacle_at.x_m, ok.obstacle_at.y_m) == (5.48, 6.02)
    err = _error({**event, "kind": "arrived", "node_id": "n1", "obstacle_at": at})
    assert str(err) == "event.obstacle: only the protective field's events, not arrived"
    err = _error({**event, "kind": "blocked", "obstacle": "person", "blocked_for_s": 10.0,
                  "obstacle_at": {"x_m": 5.48}})  # fmt: skip
    assert str(err).startswith("event.obstacle_at.y_m: ")
