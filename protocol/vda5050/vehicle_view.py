"""A vehicle's VDA 5050 view of its order, kept from TowFleet's own mission events.

The agent's mission executor reports facts (arrived at a node, docked, completed
...); VDA 5050 reports state: the last node, the nodes and edges still to go, and
a status per action. ``OrderView`` turns the first into the second on the
vehicle side (``robot_agent.vda5050_client``), and ``vda_state`` assembles the
whole state message from it and the agent's ``State``.

``node_ids`` maps the executor's node ids to the VDA order's (the same ids for an
order TowFleet wrote; for a third-party order only its own nodes are listed, the
transfer nodes the agent planned between them are not).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

from protocol.agent_link import EventKind, State
from protocol.vda5050.messages import (
    TERMINAL,
    ActionState,
    ActionStatus,
    EdgeState,
    Info,
    NodeState,
    VdaError,
    VdaOrder,
    VdaState,
    wrap_theta,
)

FIELD_WAITED_KEY = "blockedForS"  # a blocked warning's reference: how long it has waited [s]
RUNNING_ON_ARRIVAL = frozenset({"dock", "pick", "undock", "drop", "startCharging", "wait"})
_FINISHES = {"docked": ("dock", "pick"), "undocked": ("undock", "drop")}


@dataclass
class OrderView:
    order: VdaOrder | None = None
    node_ids: dict[str, str] = field(default_factory=dict)  # executor node id -> VDA node id
    last_index: int = 0  # index in order.nodes of the last node reached
    actions: dict[str, ActionState] = field(default_factory=dict)
    action_node: dict[str, int] = field(default_factory=dict)  # actionId -> node index
    instant: list[ActionState] = field(default_factory=list)
    errors: list[VdaError] = field(default_factory=list)
    done: bool = False  # finished, failed or cancelled: nothing left to drive
    last_node_id: str = ""
    last_sequence_id: int = 0

    def start(self, order: VdaOrder, node_ids: dict[str, str]) -> None:
        """A new order (or an update: actions already reported keep their status)."""
        same = self.order is not None and self.order.orderId == order.orderId
        old = self.actions if same else {}
        reached = (self.last_node_id, self.last_sequence_id) if same else None
        self.order, self.node_ids = order, node_ids
        self.last_index, self.done = 0, False
        self.actions, self.action_node = {}, {}
        self.errors = [e for e in self.errors if e.errorLevel == "WARNING"] if not same else []
        for i, node in enumerate(order.nodes):
            for a in node.actions:
                self.action_node[a.actionId] = i
                self.actions[a.actionId] = old.get(a.actionId) or ActionState(
                    actionId=a.actionId, actionType=a.actionType, actionStatus="WAITING"
                )
        for e in order.edges:
            for a in e.actions:
                self.actions[a.actionId] = old.get(a.actionId) or ActionState(
                    actionId=a.actionId, actionType=a.actionType, actionStatus="WAITING"
                )
        # an update goes on from the node reached, never back to the order's first
        at = [(n.nodeId, n.sequenceId) for n in order.nodes]
        self._reach(at.index(reached) if reached in at else 0)

    def _reach(self, index: int) -> None:
        assert self.order is not None
        self.last_index = max(self.last_index, index)
        node = self.order.nodes[self.last_index]
        self.last_node_id, self.last_sequence_id = node.nodeId, node.sequenceId
        for action_id, at in self.action_node.items():
            state = self.actions[action_id]
            waiting = at == self.last_index and state.actionStatus == "WAITING"
            if waiting and state.actionType in RUNNING_ON_ARRIVAL:
                self._set(action_id, "RUNNING")
        for e in self.order.edges:  # edges behind the vehicle: their lane action is done
            if e.sequenceId < node.sequenceId:
                for a in e.actions:
                    self._set(a.actionId, "FINISHED")
            elif e.sequenceId == node.sequenceId + 1 and e.released:
                for a in e.actions:
                    if self.actions[a.actionId].actionStatus == "WAITING":
                        self._set(a.actionId, "RUNNING")

    def _set(self, action_id: str, status: ActionStatus, result: str | None = None) -> None:
        old = self.actions[action_id]
        if old.actionStatus in TERMINAL:
            return
        self.actions[action_id] = old.model_copy(
            update={"actionStatus": status, "resultDescription": result}
        )

    def on_event(
        self,
        kind: EventKind,
        node_id: str | None,
        reason: str | None,
        *,
        obstacle: str | None = None,
        blocked_for_s: float | None = None,
    ) -> None:
        """Apply one mission event of the current order (``obstacle`` and
        ``blocked_for_s``: a ``blocked`` one's, written as the warning's references)."""
        if self.order is None:
            return
        if kind == "arrived" and node_id is not None:
            vda_id = self.node_ids.get(node_id)
            ids = [n.nodeId for n in self.order.nodes]
            if vda_id in ids:
                self._reach(ids.index(vda_id))
        elif kind in _FINISHES:
            self._finish_at_node(_FINISHES[kind], "FINISHED", reason)
        elif kind == "dock_failed":
            self._finish_at_node(("dock", "pick"), "FAILED", reason)
        elif kind == "completed":
            self._reach(len(self.order.nodes) - 1)
            for action_id in self.actions:
                self._set(action_id, "FINISHED")
            self.done = True
        elif kind in ("order_failed", "cancelled", "lane_lost", "coupling_fault"):
            for action_id in self.actions:
                self._set(action_id, "FAILED", reason)
            self.done = True
            if kind != "cancelled":
                self.errors.append(_error(kind, reason, self.order.orderId))
        elif kind in ("blocked", "emergency_stop"):  # the protective field's reports
            refs = {"obstacle": obstacle, FIELD_WAITED_KEY: blocked_for_s}
            warning = _error(kind, reason, self.order.orderId, level="WARNING", refs=refs)
            self.errors = [e for e in self.errors if e.errorType != kind] + [warning]
        elif kind == "unblocked":
            self.errors = [
                e for e in self.errors if e.errorType not in ("blocked", "emergency_stop")
            ]

    def _finish_at_node(
        self, types: tuple[str, ...], status: ActionStatus, why: str | None
    ) -> None:
        for action_id, at in self.action_node.items():
            state = self.actions[action_id]
            open_here = at <= self.last_index and state.actionStatus not in TERMINAL
            if open_here and state.actionType in types:
                self._set(action_id, status, why)
                return

    def instant_done(self, action_id: str, action_type: str, status: ActionStatus,
                     result: str | None = None) -> None:  # fmt: skip
        """An instant action's outcome (the standard reports them in actionStates too)."""
        self.instant = [a for a in self.instant if a.actionId != action_id][-19:]
        self.instant.append(
            ActionState(
                actionId=action_id,
                actionType=action_type,
                actionStatus=status,
                resultDescription=result,
            )
        )

    def remaining(self) -> tuple[list[NodeState], list[EdgeState]]:
        """Nodes and edges still to traverse (the last node reached is no longer listed)."""
        if self.order is None or self.done:
            return [], []
        seq = self.last_sequence_id
        nodes = [
            NodeState(
                nodeId=n.nodeId,
                sequenceId=n.sequenceId,
                released=n.released,
                nodeDescription=n.nodeDescription,
                nodePosition=n.nodePosition,
            )
            for n in self.order.nodes
            if n.sequenceId > seq
        ]
        edges = [
            EdgeState(edgeId=e.edgeId, sequenceId=e.sequenceId, released=e.released)
            for e in self.order.edges
            if e.sequenceId > seq
        ]
        return nodes, edges


def _error(
    kind: str,
    reason: str | None,
    order_id: str,
    *,
    level: str = "FATAL",
    refs: Mapping[str, object] | None = None,
) -> VdaError:
    more = [{"referenceKey": k, "referenceValue": str(v)} for k, v in (refs or {}).items() if v]
    return VdaError.model_validate(
        {
            "errorType": {"order_failed": "orderError"}.get(kind, kind),
            "errorLevel": level,
            "errorDescription": reason or kind,
            "errorReferences": [{"referenceKey": "orderId", "referenceValue": order_id}, *more],
        }
    )


def vda_state(view: OrderView, state: State, header: dict[str, object], *, map_id: str) -> VdaState:
    """The state message: the order from ``view``, the robot from the agent's ``state``."""
    nodes, edges = view.remaining()
    order = view.order
    speed = state.speed_mps
    yaw = state.pose.yaw_rad
    errors = [*view.errors]
    for e in state.errors:
        if all(x.errorType != e.code for x in errors):
            errors.append(
                VdaError(
                    errorType=e.code,
                    errorLevel="FATAL" if e.level == "fatal" else "WARNING",
                    errorDescription=e.message,
                )
            )
    info = [
        Info(infoType="robotMode", infoLevel="INFO", infoDescription=state.mode),
        Info(
            infoType="crossTrackM", infoLevel="DEBUG", infoDescription=f"{state.cross_track_m:.3f}"
        ),
    ]
    return VdaState.model_validate(
        {
            **header,
            "orderId": order.orderId if order else "",
            "orderUpdateId": order.orderUpdateId if order else 0,
            "lastNodeId": view.last_node_id,
            "lastNodeSequenceId": view.last_sequence_id,
            "nodeStates": nodes,
            "edgeStates": edges,
            "driving": state.driving,
            "paused": state.paused,
            "newBaseRequest": bool(order and not view.done and nodes and not nodes[0].released),
            "actionStates": [*view.actions.values(), *view.instant],
            "batteryState": {
                "batteryCharge": round(100.0 * state.battery_soc, 2),
                "charging": state.charging,
            },
            "operatingMode": "AUTOMATIC",
            "errors": errors,
            "information": info,
            "safetyState": {
                "eStop": "REMOTE" if state.estopped else "NONE",
                "fieldViolation": False,
            },
            "agvPosition": {
                "x": state.pose.x_m,
                "y": state.pose.y_m,
                "theta": wrap_theta(yaw),
                "mapId": map_id,
                "positionInitialized": True,
            },
            "velocity": {"vx": speed, "vy": 0.0, "omega": 0.0},  # in the vehicle frame
        }
    )
