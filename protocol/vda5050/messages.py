"""VDA 5050 2.1 messages (the parts TowFleet sends and reads), as pydantic models.

Field names are the standard's own (camelCase), so ``model_dump(exclude_none=True)``
is the wire JSON. Units are the standard's: metres, radians, m/s, percent for the
battery. Received messages may carry fields of a later minor version or a vendor's
extensions: they are ignored (``extra="ignore"``), as the standard asks of a
receiver, while every field TowFleet reads is checked for its type.

=================  =================  =====================================
topic              direction          model
=================  =================  =====================================
order              master -> vehicle  ``VdaOrder``
instantActions     master -> vehicle  ``VdaInstantActions``
state              vehicle -> master  ``VdaState``
visualization      vehicle -> master  ``VdaVisualization``
connection         vehicle -> master  ``VdaConnection`` (retained, last will)
factsheet          vehicle -> master  ``VdaFactsheet``
=================  =================  =====================================
"""

from __future__ import annotations

import math
from datetime import UTC, datetime
from typing import Annotated, Literal

from pydantic import AliasChoices, BaseModel, ConfigDict, Field

VDA_VERSION = "2.1.0"  # the header's version this side writes
MAJOR_VERSION = "v2"  # the topic's version segment
PI_BOUND = 3.14159265359  # [rad] the schemas' bound on every theta

BlockingType = Literal["NONE", "SOFT", "HARD"]
ActionStatus = Literal["WAITING", "INITIALIZING", "PAUSED", "RUNNING", "FINISHED", "FAILED"]
ConnectionState = Literal["ONLINE", "OFFLINE", "CONNECTIONBROKEN"]
ErrorLevel = Literal["WARNING", "FATAL"]
InfoLevel = Literal["INFO", "DEBUG"]
EStop = Literal["AUTOACK", "MANUAL", "REMOTE", "NONE"]
OperatingMode = Literal["AUTOMATIC", "SEMIAUTOMATIC", "MANUAL", "SERVICE", "TEACHIN"]
Theta = Annotated[float, Field(ge=-PI_BOUND, le=PI_BOUND)]
ParamValue = list[object] | bool | float | int | str
TERMINAL: frozenset[str] = frozenset({"FINISHED", "FAILED"})


def wrap_theta(yaw_rad: float) -> float:
    """``yaw_rad`` in [-pi, pi] (the schemas bound theta; TowFleet allows one turn either way)."""
    wrapped = math.atan2(math.sin(yaw_rad), math.cos(yaw_rad))
    return max(-PI_BOUND, min(PI_BOUND, wrapped))


def vda_timestamp(when: datetime | None = None) -> str:
    """ISO 8601 UTC with milliseconds and a ``Z``, as the standard's examples write it."""
    moment = (when or datetime.now(UTC)).astimezone(UTC)
    return moment.isoformat(timespec="milliseconds").replace("+00:00", "Z")


class _Vda(BaseModel):
    model_config = ConfigDict(extra="ignore", allow_inf_nan=False)

    def wire(self) -> dict[str, object]:
        """The JSON object to publish (absent optionals left out, as the schemas expect)."""
        return self.model_dump(mode="json", exclude_none=True)


class Header(_Vda):
    headerId: int = Field(ge=0, description="per topic and sender, +1 per message")
    timestamp: str
    version: str = Field(pattern=r"^2\.\d+\.\d+$", description="major 2, any minor")
    manufacturer: str
    serialNumber: str


# -- parts ------------------------------------------------------------------------------


class ActionParameter(_Vda):
    key: str
    value: ParamValue


class Action(_Vda):
    actionId: str
    actionType: str
    blockingType: BlockingType = "HARD"
    actionDescription: str | None = None
    actionParameters: list[ActionParameter] | None = None

    def param(self, key: str) -> ParamValue | None:
        for p in self.actionParameters or []:
            if p.key == key:
                return p.value
        return None


class NodePosition(_Vda):
    x: float
    y: float
    theta: Theta | None = None
    allowedDeviationXY: float | None = Field(default=None, ge=0)
    allowedDeviationTheta: float | None = Field(default=None, ge=0)
    mapId: str


class Node(_Vda):
    nodeId: str
    sequenceId: int = Field(ge=0)
    released: bool
    nodeDescription: str | None = None
    nodePosition: NodePosition | None = None
    actions: list[Action] = Field(default_factory=list)


class ControlPoint(_Vda):
    x: float
    y: float
    weight: float | None = None


class Trajectory(_Vda):
    """A NURBS; TowFleet's lane polylines are degree 1 (control points = the points)."""

    degree: int = Field(ge=1)
    knotVector: list[Annotated[float, Field(ge=0, le=1)]]
    controlPoints: list[ControlPoint]


class Edge(_Vda):
    edgeId: str
    sequenceId: int = Field(ge=0)
    released: bool
    startNodeId: str
    endNodeId: str
    edgeDescription: str | None = None
    maxSpeed: float | None = Field(default=None, description="[m/s]")
    direction: str | None = Field(default=None, description="line-guided: the lane colour")
    length: float | None = Field(default=None, description="[m]")
    trajectory: Trajectory | None = None
    actions: list[Action] = Field(default_factory=list)


class AgvPosition(_Vda):
    x: float
    y: float
    theta: Theta
    mapId: str
    positionInitialized: bool
    localizationScore: float | None = Field(default=None, ge=0, le=1)


class Velocity(_Vda):
    vx: float | None = None
    vy: float | None = None
    omega: float | None = None


class NodeState(_Vda):
    nodeId: str
    sequenceId: int
    released: bool
    nodeDescription: str | None = None
    nodePosition: NodePosition | None = None


class EdgeState(_Vda):
    edgeId: str
    sequenceId: int
    released: bool
    edgeDescription: str | None = None


class ActionState(_Vda):
    actionId: str
    actionStatus: ActionStatus
    actionType: str | None = None
    actionDescription: str | None = None
    resultDescription: str | None = None


class BatteryState(_Vda):
    batteryCharge: float = Field(description="[%] state of charge")
    charging: bool
    batteryVoltage: float | None = None
    reach: int | None = Field(default=None, ge=0, description="[m]")


class Reference(_Vda):
    referenceKey: str
    referenceValue: str


class VdaError(_Vda):
    errorType: str
    errorLevel: ErrorLevel
    errorDescription: str | None = None
    errorHint: str | None = None
    errorReferences: list[Reference] | None = None


class Info(_Vda):
    infoType: str
    infoLevel: InfoLevel
    infoDescription: str | None = None
    infoReferences: list[Reference] | None = None


class SafetyState(_Vda):
    eStop: EStop
    fieldViolation: bool


class MapState(_Vda):
    mapId: str
    mapVersion: str
    mapStatus: Literal["ENABLED", "DISABLED"]


# -- messages ---------------------------------------------------------------------------


class VdaOrder(Header):
    orderId: str
    orderUpdateId: int = Field(ge=0)
    nodes: list[Node] = Field(min_length=1)
    edges: list[Edge] = Field(default_factory=list)
    zoneSetId: str | None = None


class VdaInstantActions(Header):
    # 2.0 and 2.1 name the list "actions"; 1.1 named it "instantActions", which
    # vda-5050-lib 1.4 still writes and reads in 2.0 (docs/vda5050.md, "Disagreements").
    actions: list[Action] = Field(validation_alias=AliasChoices("actions", "instantActions"))


class VdaState(Header):
    orderId: str
    orderUpdateId: int = Field(ge=0)
    lastNodeId: str
    lastNodeSequenceId: int = Field(ge=0)
    nodeStates: list[NodeState]
    edgeStates: list[EdgeState]
    driving: bool
    actionStates: list[ActionState]
    batteryState: BatteryState
    operatingMode: OperatingMode
    errors: list[VdaError]
    safetyState: SafetyState
    paused: bool | None = None
    newBaseRequest: bool | None = None
    distanceSinceLastNode: float | None = Field(default=None, description="[m]")
    agvPosition: AgvPosition | None = None
    velocity: Velocity | None = None
    information: list[Info] | None = None
    maps: list[MapState] | None = None
    zoneSetId: str | None = None


class VdaVisualization(Header):
    agvPosition: AgvPosition | None = None
    velocity: Velocity | None = None


class VdaConnection(Header):
    connectionState: ConnectionState


class VdaFactsheet(Header):
    """The vehicle's description (its parts are plain JSON: see ``protocol.vda5050.factsheet``)."""

    typeSpecification: dict[str, object]
    physicalParameters: dict[str, object]
    protocolLimits: dict[str, object]
    protocolFeatures: dict[str, object]
    agvGeometry: dict[str, object]
    loadSpecification: dict[str, object]
    vehicleConfig: dict[str, object] | None = None
