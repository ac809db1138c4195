"""Agent-link messages, version 1.0 (docs/agent-link.md), modelled on VDA 5050.

One JSON object per WebSocket text frame, told apart by ``type``:

=================  ==============  ============================================
type               direction       purpose
=================  ==============  ============================================
hello              agent -> disp.  first frame: who I am, my order progress
state              agent -> disp.  ~5 Hz: pose, mode, battery, progress, errors
event              agent -> disp.  numbered facts (docked, completed ...), acked
telemetry          agent -> disp.  optional 1-2 Hz: waypoints, thumbnails
connection         agent -> disp.  "offline": a graceful goodbye
heartbeat          both            liveness when nothing else is sent
order              disp. -> agent  nodes and edges to drive, actions at nodes
instant_action     disp. -> agent  pause, resume, cancel, estop, release_estop,
                                   retry_docking
ack                disp. -> agent  events up to ``up_to_seq`` are applied
error              disp. -> agent  a frame was refused, naming the field
=================  ==============  ============================================

``parse_message`` validates a frame and raises ``LinkMessageError`` naming the
offending field; it never lets a pydantic traceback through. The limits, names and
shared parts live in ``protocol.link_parts`` and are re-exported here.
"""

from __future__ import annotations

import base64
import binascii
import json
import re
from datetime import UTC, datetime
from typing import Annotated, Any, Literal

from pydantic import (
    AwareDatetime,
    BaseModel,
    Field,
    TypeAdapter,
    ValidationError,
    field_validator,
    model_validator,
)

from protocol import link_parts
from protocol.errors import TowFleetError
from protocol.link_parts import (
    CLOSE_BY_DISPATCHER,
    CLOSE_FORBIDDEN,
    CLOSE_GOING_AWAY,
    CLOSE_HEARTBEAT_TIMEOUT,
    CLOSE_INTERNAL_ERROR,
    CLOSE_NORMAL,
    CLOSE_PROTOCOL_ERROR,
    CLOSE_REPLACED,
    CLOSE_UNAUTHENTICATED,
    EVENTS_NEEDING_REASON,
    FATAL_CLOSE_CODES,
    LINK_PATH,
    MAX_ACTIONS_PER_NODE,
    MAX_COORD_M,
    MAX_DISTANCE_M,
    MAX_ERRORS,
    MAX_MESSAGE_BYTES,
    MAX_NODES,
    MAX_SEQ,
    MAX_SPEED_MPS,
    MAX_TAG_ID,
    MAX_THUMBNAIL_BYTES,
    MAX_TRAJECTORY_POINTS,
    MAX_TURNS_PER_EDGE,
    MAX_WAYPOINTS,
    MAX_YAW_RAD,
    PROTOCOL_VERSION,
    ROBOT_ID_PATTERN,
    XY,
    CoordinateM,
    DistanceM,
    DriveMode,
    ErrorEntry,
    Identifier,
    InstantActionType,
    NodeAction,
    NodeActionType,
    NodePosition,
    OrderEdge,
    OrderNode,
    OrderProgress,
    OrderStatus,
    Point,
    Pose,
    Reason,
    RobotId,
    RobotMode,
    SeqNumber,
    TurnHint,
    YawRad,
    _Part,
)

__all__ = [
    "CLOSE_BY_DISPATCHER",
    "CLOSE_FORBIDDEN",
    "CLOSE_GOING_AWAY",
    "CLOSE_HEARTBEAT_TIMEOUT",
    "CLOSE_INTERNAL_ERROR",
    "CLOSE_NORMAL",
    "CLOSE_PROTOCOL_ERROR",
    "CLOSE_REPLACED",
    "CLOSE_UNAUTHENTICATED",
    "EVENTS_NEEDING_REASON",
    "FATAL_CLOSE_CODES",
    "FIELD_EVENT_KINDS",
    "LINK_PATH",
    "MAX_ACTIONS_PER_NODE",
    "MAX_COORD_M",
    "MAX_DISTANCE_M",
    "MAX_ERRORS",
    "MAX_MESSAGE_BYTES",
    "MAX_NODES",
    "MAX_SEQ",
    "MAX_SPEED_MPS",
    "MAX_TAG_ID",
    "MAX_THUMBNAIL_BYTES",
    "MAX_TRAJECTORY_POINTS",
    "MAX_TURNS_PER_EDGE",
    "MAX_WAYPOINTS",
    "MAX_YAW_RAD",
    "MESSAGE_TYPES",
    "PROTOCOL_VERSION",
    "ROBOT_ID_PATTERN",
    "XY",
    "Ack",
    "Connection",
    "CoordinateM",
    "DistanceM",
    "DriveMode",
    "ErrorEntry",
    "Event",
    "EventKind",
    "Heartbeat",
    "Hello",
    "Identifier",
    "InstantAction",
    "InstantActionType",
    "LinkError",
    "LinkMessageError",
    "Message",
    "NodeAction",
    "NodeActionType",
    "NodePosition",
    "ObstacleKind",
    "Order",
    "OrderEdge",
    "OrderNode",
    "OrderProgress",
    "OrderStatus",
    "Point",
    "Pose",
    "Reason",
    "RobotId",
    "RobotMode",
    "SeqNumber",
    "State",
    "Telemetry",
    "TurnHint",
    "YawRad",
    "encode_message",
    "parse_message",
    "utc_now",
]


# --- the protective field (issue 14, section 2): blocked robots, emergency stops ------
# An agent whose depth camera holds it before something in its way longer than its
# limit says ``blocked`` (what it takes the obstacle for and how long it has waited),
# and ``unblocked`` when it drives on; ``emergency_stop`` is a stop harder than the
# comfort limits, made only to avoid a collision.
ObstacleKind = Literal["person", "object", "robot", "obstacle"]
FIELD_EVENT_KINDS: frozenset[str] = frozenset({"blocked", "unblocked", "emergency_stop"})
EventKind = Literal[link_parts.EventKind, "blocked", "unblocked", "emergency_stop"]
# --- end of the protective field's block -----------------------------------------------


class LinkMessageError(TowFleetError, ValueError):
    """A frame that is not a valid 1.0 message; ``field`` is the dotted path at fault."""

    def __init__(self, field: str, reason: str) -> None:
        super().__init__(f"{field}: {reason}")
        self.field = field
        self.reason = reason


def utc_now() -> datetime:
    return datetime.now(UTC)


class _Message(_Part):
    protocol_version: Literal["1.0"] = PROTOCOL_VERSION
    timestamp: AwareDatetime = Field(default_factory=utc_now, description="when it was sent")


# -- messages ---------------------------------------------------------------------------


class Hello(_Message):
    """The agent's first frame on every connection."""

    type: Literal["hello"] = "hello"
    robot_id: RobotId
    agent_version: str = Field(min_length=1, max_length=64)
    agent_session: Identifier = Field(description="random per agent start; scopes event seq")
    last_event_seq: SeqNumber = Field(default=0, description="highest event seq issued so far")
    progress: OrderProgress | None = None


class Order(_Message):
    type: Literal["order"] = "order"
    order_id: Identifier
    order_update_id: SeqNumber = 0
    nodes: list[OrderNode] = Field(min_length=1, max_length=MAX_NODES)
    edges: list[OrderEdge] = Field(default_factory=list, max_length=MAX_NODES - 1)

    @model_validator(mode="after")
    def _graph(self) -> Order:
        if len(self.edges) != len(self.nodes) - 1:
            raise ValueError(f"edges: {len(self.nodes)} nodes need {len(self.nodes) - 1} edges")
        _unique([n.node_id for n in self.nodes], "nodes", "node_id")
        _unique([e.edge_id for e in self.edges], "edges", "edge_id")
        _unique([a.action_id for n in self.nodes for a in n.actions], "actions", "action_id")
        for i, node in enumerate(self.nodes):
            if node.sequence_id != 2 * i:
                raise ValueError(f"nodes[{i}].sequence_id: must be {2 * i}")
        for i, edge in enumerate(self.edges):
            a, b = self.nodes[i].node_id, self.nodes[i + 1].node_id
            if (edge.start_node_id, edge.end_node_id) != (a, b):
                raise ValueError(f"edges[{i}]: must run from node {a!r} to node {b!r}")
            if edge.sequence_id != 2 * i + 1:
                raise ValueError(f"edges[{i}].sequence_id: must be {2 * i + 1}")
        _check_base(self)
        return self

    @property
    def base_end(self) -> int:
        """Index of the last released node: the robot may drive no further (VDA 5050)."""
        return sum(1 for n in self.nodes if n.released) - 1


class InstantAction(_Message):
    type: Literal["instant_action"] = "instant_action"
    action_id: Identifier
    action_type: InstantActionType
    order_id: Identifier | None = Field(
        default=None, description="cancel: the order meant (None: any)"
    )
    reason: Reason | None = None


class State(_Message):
    """The agent's view of itself, about 5 times a second."""

    type: Literal["state"] = "state"
    robot_id: RobotId
    order_id: Identifier | None = None
    order_update_id: SeqNumber | None = None
    order_status: OrderStatus | None = Field(
        default=None, description="of order_id, which stays reported until the next order"
    )
    last_node_id: Identifier | None = None
    last_node_index: int | None = Field(default=None, ge=0, lt=MAX_NODES)
    edge_distance_done_m: DistanceM = 0.0
    pose: Pose = Field(description="the agent's own estimate (drifting pose sensor)")
    mode: RobotMode
    battery_soc: float = Field(ge=0, le=1, description="state of charge, 0..1")
    charging: bool = False
    speed_mps: float = Field(default=0.0, ge=0, le=MAX_SPEED_MPS)
    cross_track_m: float = Field(
        default=0.0, ge=-10, le=10, description="signed, + = left of the lane"
    )
    errors: list[ErrorEntry] = Field(default_factory=list, max_length=MAX_ERRORS)
    paused: bool = False
    estopped: bool = False
    driving: bool = False


class Event(_Message):
    """A fact the dispatcher must not miss: buffered and replayed until acknowledged."""

    type: Literal["event"] = "event"
    robot_id: RobotId
    agent_session: Identifier
    seq: int = Field(ge=1, le=MAX_SEQ, description="1, 2, 3 ... per agent session, no gaps")
    kind: EventKind
    order_id: Identifier | None = None
    node_id: Identifier | None = None
    station: str | None = Field(default=None, max_length=64)
    reason: Reason | None = None
    pose: Pose | None = None
    tag_id: int | None = Field(
        default=None,
        ge=0,
        le=MAX_TAG_ID,
        description="arrived only: the floor fiducial that confirmed the arrival, "
        "None if none was seen within the node's confirm radius (dead reckoning)",
    )
    # the protective field's events (FIELD_EVENT_KINDS) only:
    obstacle: ObstacleKind | None = Field(
        default=None, description="blocked, emergency_stop: what the depth camera suggests"
    )
    blocked_for_s: float | None = Field(
        default=None, ge=0, le=1e6, description="blocked, unblocked: how long it has waited"
    )
    obstacle_at: Point | None = Field(
        default=None,
        description="blocked, emergency_stop: where the depth camera saw it, in G "
        "(the robot's own pose estimate, so it drifts with it)",
    )

    @model_validator(mode="after")
    def _reason_when_needed(self) -> Event:
        if self.kind in EVENTS_NEEDING_REASON and not self.reason:
            raise ValueError(f"reason: a {self.kind} event needs a reason")
        if self.kind == "arrived" and self.node_id is None:
            raise ValueError("node_id: an arrived event needs node_id")
        if self.kind != "arrived" and self.tag_id is not None:
            raise ValueError(f"tag_id: only an arrived event names a tag, not a {self.kind} event")
        if self.kind == "blocked" and (self.obstacle is None or self.blocked_for_s is None):
            raise ValueError("obstacle: a blocked event names its obstacle and blocked_for_s")
        if self.kind not in FIELD_EVENT_KINDS and (
            self.obstacle or self.blocked_for_s or self.obstacle_at
        ):
            raise ValueError(f"obstacle: only the protective field's events, not {self.kind}")
        return self


def _image_b64(value: str | None, magic: bytes, what: str) -> str | None:
    if value is None:
        return None
    if len(value) > 4 * ((MAX_THUMBNAIL_BYTES + 2) // 3):
        raise ValueError(f"{what} is larger than {MAX_THUMBNAIL_BYTES} bytes")
    try:
        data = base64.b64decode(value, validate=True)
    except binascii.Error:
        raise ValueError(f"{what} is not valid base64") from None
    if not data.startswith(magic):
        raise ValueError(f"{what} does not start with the {what.split()[0]} signature")
    return value


class Telemetry(_Message):
    """Optional extras at 1-2 Hz for the dashboard (never needed to run a ride)."""

    type: Literal["telemetry"] = "telemetry"
    robot_id: RobotId
    waypoints: list[XY] = Field(default_factory=list, max_length=MAX_WAYPOINTS)
    virtual_arc: list[XY] = Field(default_factory=list, max_length=MAX_WAYPOINTS)
    camera_jpeg_b64: str | None = None
    lane_mask_png_b64: str | None = None

    @field_validator("camera_jpeg_b64")
    @classmethod
    def _jpeg(cls, v: str | None) -> str | None:
        return _image_b64(v, b"\xff\xd8\xff", "JPEG thumbnail")

    @field_validator("lane_mask_png_b64")
    @classmethod
    def _png(cls, v: str | None) -> str | None:
        return _image_b64(v, b"\x89PNG\r\n\x1a\n", "PNG lane mask")


class Connection(_Message):
    """VDA 5050's connection topic: the agent says "offline" before closing on purpose."""

    type: Literal["connection"] = "connection"
    robot_id: RobotId
    state: Literal["online", "offline", "connection_broken"]


class Heartbeat(_Message):
    type: Literal["heartbeat"] = "heartbeat"


class Ack(_Message):
    """Events of ``agent_session`` with seq <= ``up_to_seq`` are applied; drop them."""

    type: Literal["ack"] = "ack"
    agent_session: Identifier
    up_to_seq: SeqNumber


class LinkError(_Message):
    """A frame the dispatcher refused (the link stays up unless it is closed after)."""

    type: Literal["error"] = "error"
    code: Literal["invalid_message", "unexpected_message", "wrong_robot"]
    field: str = Field(max_length=200)
    reason: Reason


Message = Annotated[
    Hello
    | Order
    | InstantAction
    | State
    | Event
    | Telemetry
    | Connection
    | Heartbeat
    | Ack
    | LinkError,
    Field(discriminator="type"),
]
_MODELS: tuple[type[BaseModel], ...] = (Hello, Order, InstantAction, State, Event, Telemetry)
_MODELS += (Connection, Heartbeat, Ack, LinkError)
MESSAGE_TYPES: dict[str, type[BaseModel]] = {m.model_fields["type"].default: m for m in _MODELS}
_ADAPTER: TypeAdapter[Message] = TypeAdapter(Message)


def _check_base(order: Order) -> None:
    """The base (released nodes and edges) is a prefix: node 0, then edge k with node k + 1."""
    if not order.nodes[0].released:
        raise ValueError("nodes[0].released: the first node is where the robot is: released")
    base = True
    for i, node in enumerate(order.nodes[1:], start=1):
        if node.released and not base:
            raise ValueError(f"nodes[{i}].released: a released node after an unreleased one")
        if order.edges[i - 1].released != node.released:
            raise ValueError(
                f"edges[{i - 1}].released: must equal nodes[{i}].released (an edge is "
                "released with the node it leads to)"
            )
        base = node.released


def _unique(values: list[str], collection: str, field: str) -> None:
    seen: set[str] = set()
    for i, v in enumerate(values):
        if v in seen:
            raise ValueError(f"{collection}[{i}].{field}: duplicate value {v!r}")
        seen.add(v)


def _where(loc: tuple[int | str, ...], msg_type: str) -> str:
    out = msg_type
    for part in loc[1:]:  # loc[0] is the union tag
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}"
    return out


def parse_message(raw: str | bytes) -> Message:
    """Decode and validate one frame; ``LinkMessageError`` names the field at fault."""
    if len(raw) > MAX_MESSAGE_BYTES:
        raise LinkMessageError("(frame)", f"{len(raw)} bytes exceed {MAX_MESSAGE_BYTES}")
    try:
        data: Any = json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise LinkMessageError("(frame)", f"not valid JSON: {exc}") from None
    except RecursionError:
        # No message nests more than a few levels; a frame of 20 000 brackets would
        # otherwise escape as an error the receiver does not expect.
        raise LinkMessageError("(frame)", "JSON nested too deeply") from None
    if not isinstance(data, dict):
        raise LinkMessageError("(frame)", f"must be a JSON object, got {type(data).__name__}")
    msg_type = data.get("type")
    if msg_type not in MESSAGE_TYPES:
        known = ", ".join(MESSAGE_TYPES)
        got = "missing" if msg_type is None else f"unknown message type {msg_type!r}"
        raise LinkMessageError("type", f"{got} (expected one of: {known})")
    if data.get("protocol_version") != PROTOCOL_VERSION:
        raise LinkMessageError(
            f"{msg_type}.protocol_version",
            f"unsupported version {data.get('protocol_version')!r}; this side speaks "
            f"{PROTOCOL_VERSION!r}",
        )
    try:
        return _ADAPTER.validate_python(data)
    except ValidationError as exc:
        errors = exc.errors()
        where, reason = _describe(errors[0], msg_type)
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        raise LinkMessageError(where, reason + more) from None


_FIELD_PREFIX = re.compile(r"^([a-z_][a-z0-9_]*(?:\[\d+\])?(?:\.[a-z_][a-z0-9_]*(?:\[\d+\])?)*): ")


def _describe(err: Any, msg_type: str) -> tuple[str, str]:
    """(field path, reason) of one pydantic error; validators may prefix "field: "."""
    where = _where(tuple(err["loc"]), msg_type)
    reason = str(err["msg"]).removeprefix("Value error, ")
    if err["type"] == "missing":
        return where, "required field is missing"
    if err["type"] == "extra_forbidden":
        return where, "unknown field"
    if (m := _FIELD_PREFIX.match(reason)) is not None:
        return f"{where}.{m.group(1)}", reason[m.end() :]
    value = err.get("input")
    if not isinstance(value, dict | list):
        shown = json.dumps(value, default=str)
        if len(shown) <= 60:  # a long value (an image) would drown the reason
            reason += f" (got {shown})"
    return where, reason


def encode_message(message: BaseModel) -> str:
    """The frame text of a message (compact JSON)."""
    return message.model_dump_json()
