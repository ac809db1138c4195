"""The dispatcher's reading of a vehicle's VDA 5050 states: TowFleet states and events.

VDA 5050 has no events: progress is in the state (``lastNodeId``, the nodes
still to go, a status per action). ``VehicleTracker`` keeps the TowFleet order
last sent to one vehicle and turns each new state into the TowFleet ``State`` the
dispatcher's services read and the events (arrived, docked, undocked, completed,
dock_failed, order_failed, cancelled) that follow from it, each once, in the
order they happened: for each node reached, its arrival, then its actions' ends.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass, field
from typing import get_args

from protocol.agent_link import (
    ErrorEntry,
    EventKind,
    ObstacleKind,
    Order,
    OrderProgress,
    Pose,
    State,
)
from protocol.link_parts import MAX_COORD_M, OrderStatus, RobotMode
from protocol.vda5050.actions import NODE_ACTION_TO_VDA
from protocol.vda5050.messages import TERMINAL, ActionState, VdaState
from protocol.vda5050.vehicle_view import FIELD_WAITED_KEY

_CODE = re.compile(r"[^A-Za-z0-9_.:-]")
_MODES: frozenset[str] = frozenset({"standalone", "towing", "docking", "idle"})
_DOCK_TYPES = frozenset({"dock", "pick"})
_UNDOCK_TYPES = frozenset({"undock", "drop"})
_FIELD_KINDS = frozenset({"blocked", "emergency_stop"})


@dataclass(frozen=True)
class EventDraft:
    """An event the state implies; the bridge numbers it and hands it to the listener."""

    kind: EventKind
    order_id: str
    node_id: str | None = None
    station: str | None = None
    reason: str | None = None
    obstacle: ObstacleKind | None = None  # blocked: what the robot takes it for
    blocked_for_s: float | None = None  # blocked: how long it had waited


@dataclass
class VehicleTracker:
    robot_id: str
    order: Order | None = None
    reached: int = -1  # index of the last node whose arrival was reported
    reported: set[str] = field(default_factory=set)  # actionIds whose end was reported
    cancel_ids: set[str] = field(default_factory=set)  # our cancelOrder instant actions
    fatal_seen: set[str] = field(default_factory=set)
    ended: OrderStatus | None = None
    last: VdaState | None = None
    field: set[str] = field(default_factory=set)  # the protective field's warnings shown now

    def sent(self, order: Order) -> None:
        """An order (or an update of the same order) left for the vehicle."""
        if self.order is None or self.order.order_id != order.order_id:
            self.reached, self.reported, self.ended = -1, set(), None
            self.fatal_seen, self.field = set(), set()
        self.order = order

    def progress(self, state: VdaState) -> OrderProgress | None:
        """The vehicle's own view of its order, for the hello of a (re)connect."""
        if not state.orderId:
            return None
        index = self._index_of(state) if self._ours(state) else state.lastNodeSequenceId // 2
        status = self._status(state) if self._ours(state) else "executing"
        return OrderProgress.model_validate(
            {
                "order_id": state.orderId,
                "order_update_id": min(state.orderUpdateId, 2**31 - 1),
                "last_node_index": max(0, index),
                "last_node_id": state.lastNodeId or "n0",
                "status": status,
            }
        )

    def observe(self, state: VdaState) -> list[EventDraft]:
        """Events implied by ``state`` that were not reported yet."""
        self.last = state
        if self.order is not None and not self._ours(state) and self.ended is None:
            return self._rejection(state)
        if not self._ours(state) or self.ended is not None:
            return []
        order = self.order
        assert order is not None
        out: list[EventDraft] = []
        index = self._index_of(state)
        statuses = {a.actionId: a for a in state.actionStates}
        cancelled = any(_finished(statuses.get(c)) for c in self.cancel_ids)
        for i in range(max(0, self.reached), index + 1):
            node = order.nodes[i]
            if i > self.reached:
                out.append(EventDraft("arrived", order.order_id, node.node_id, node.station))
                self.reached = i
            if not cancelled:  # a cancel fails the actions left: not a docking failure
                out += self._action_ends(i, statuses, state)
        if cancelled:
            self.ended = "cancelled"
            return [*out, EventDraft("cancelled", order.order_id, reason="cancelled on the robot")]
        out += self._failures(state)
        out += self._field_events(state)
        if not out or out[-1].kind not in ("dock_failed", "order_failed"):
            out += self._end(state, statuses, index)
        return out

    def to_state(self, state: VdaState) -> State | None:
        """The TowFleet ``State`` of a VDA state (None without a position to report)."""
        pos = state.agvPosition
        if pos is None or abs(pos.x) > MAX_COORD_M or abs(pos.y) > MAX_COORD_M:
            return None
        v = state.velocity
        speed = math.hypot(v.vx or 0.0, v.vy or 0.0) if v is not None else 0.0
        ours = self._ours(state)
        return State.model_validate(
            {
                "robot_id": self.robot_id,
                "order_id": state.orderId or None,
                "order_update_id": min(state.orderUpdateId, 2**31 - 1) if state.orderId else None,
                "order_status": (self._status(state) if ours else None) if state.orderId else None,
                "last_node_id": _identifier(state.lastNodeId),
                "last_node_index": max(0, self._index_of(state)) if ours else None,
                "edge_distance_done_m": max(0.0, min(state.distanceSinceLastNode or 0.0, 1e4)),
                "pose": Pose(x_m=pos.x, y_m=pos.y, yaw_rad=pos.theta),
                "mode": self._mode(state),
                "battery_soc": max(0.0, min(1.0, state.batteryState.batteryCharge / 100.0)),
                "charging": state.batteryState.charging,
                "speed_mps": min(speed, 3.0),
                "errors": [
                    _error_entry(e.errorType, e.errorLevel, e.errorDescription)
                    for e in state.errors[:16]
                ],
                "paused": bool(state.paused),
                "estopped": state.safetyState.eStop != "NONE",
                "driving": state.driving,
            }
        )

    # -- helpers ------------------------------------------------------------------------

    def _ours(self, state: VdaState) -> bool:
        return self.order is not None and state.orderId == self.order.order_id

    def _index_of(self, state: VdaState) -> int:
        assert self.order is not None
        ids = [n.node_id for n in self.order.nodes]
        if state.lastNodeId in ids:
            return ids.index(state.lastNodeId)
        return self.reached  # a node not in our order (the start): nothing reached yet

    def _status(self, state: VdaState) -> OrderStatus:
        if self.ended is not None:
            return self.ended
        return "paused" if state.paused else "executing"

    def _mode(self, state: VdaState) -> RobotMode:
        for info in state.information or []:
            if info.infoType == "robotMode" and info.infoDescription in _MODES:
                return info.infoDescription  # type: ignore[return-value]
        running = {a.actionType for a in state.actionStates if a.actionStatus == "RUNNING"}
        if running & (_DOCK_TYPES | _UNDOCK_TYPES):
            return "docking"
        if not state.driving:
            return "idle"
        order, index = self.order, self._index_of(state) if self._ours(state) else -1
        if order is not None and 0 <= index < len(order.edges):
            return order.edges[index].drive_mode
        return "standalone"

    def _action_ends(
        self, index: int, statuses: dict[str, ActionState], state: VdaState
    ) -> list[EventDraft]:
        assert self.order is not None
        node, out = self.order.nodes[index], []
        for action in node.actions:
            reported = statuses.get(action.action_id)
            if reported is None or reported.actionStatus not in TERMINAL:
                break  # actions at a node end in order: wait for this one
            if action.action_id in self.reported:
                continue
            self.reported.add(action.action_id)
            vda_type = NODE_ACTION_TO_VDA[action.action_type]
            failed = reported.actionStatus == "FAILED"
            why = reported.resultDescription or _error_text(state) or f"{vda_type} failed"
            if action.action_type == "dock":
                kind: EventKind = "dock_failed" if failed else "docked"
            elif action.action_type == "undock" and not failed:
                kind = "undocked"
            elif failed:
                kind = "order_failed"
            else:
                continue
            self.ended = "failed" if failed else None
            out.append(EventDraft(kind, self.order.order_id, node.node_id, node.station,
                                  why if failed else None))  # fmt: skip
            if failed:
                break
        return out

    def _rejection(self, state: VdaState) -> list[EventDraft]:
        """The vehicle refused our order: an error naming its orderId (VDA 5050 6.6), while
        it still reports another order."""
        assert self.order is not None
        for e in state.errors:
            refs = {(r.referenceKey, r.referenceValue) for r in e.errorReferences or []}
            if ("orderId", self.order.order_id) in refs:
                self.ended = "failed"
                why = f"refused by the vehicle: {e.errorType}: {e.errorDescription or ''}"
                return [EventDraft("order_failed", self.order.order_id, reason=why[:500])]
        return []

    def _field_events(self, state: VdaState) -> list[EventDraft]:
        """The protective field's WARNING errors (``vehicle_view``) as the events they
        were on the robot: ``blocked`` and ``emergency_stop`` when one appears,
        ``unblocked`` when a ``blocked`` goes (traffic re-plans around a held robot)."""
        assert self.order is not None
        shown = {e.errorType: e for e in state.errors if e.errorType in _FIELD_KINDS}
        out = []
        for kind in sorted(shown.keys() - self.field):
            e = shown[kind]
            refs = {r.referenceKey: r.referenceValue for r in e.errorReferences or []}
            if kind == "blocked":
                out.append(EventDraft("blocked", self.order.order_id, reason=e.errorDescription,
                                      obstacle=_obstacle(refs.get("obstacle")),
                                      blocked_for_s=_seconds(refs.get(FIELD_WAITED_KEY))))  # fmt: skip
            else:
                out.append(EventDraft("emergency_stop", self.order.order_id,
                                      reason=e.errorDescription))  # fmt: skip
        if "blocked" in self.field and "blocked" not in shown:
            out.append(EventDraft("unblocked", self.order.order_id))
        self.field = set(shown)
        return out

    def _failures(self, state: VdaState) -> list[EventDraft]:
        """A new FATAL error while the order runs fails it (the standard's errorLevel)."""
        assert self.order is not None
        for e in state.errors:
            key = f"{e.errorType}:{e.errorDescription}"
            if e.errorLevel == "FATAL" and key not in self.fatal_seen:
                self.fatal_seen.add(key)
                if self.ended is None:
                    self.ended = "failed"
                    why = f"{e.errorType}: {e.errorDescription or 'fatal error'}"[:500]
                    return [EventDraft("order_failed", self.order.order_id, reason=why)]
        return []

    def _end(
        self, state: VdaState, statuses: dict[str, ActionState], index: int
    ) -> list[EventDraft]:
        assert self.order is not None
        order_id = self.order.order_id
        actions = [a.action_id for n in self.order.nodes for a in n.actions]
        all_done = all(a in self.reported or _finished(statuses.get(a)) for a in actions)
        at_end = index == len(self.order.nodes) - 1 and not state.nodeStates
        if at_end and all_done and not state.driving:
            self.ended = "finished"
            return [EventDraft("completed", order_id)]
        return []


def _finished(state: ActionState | None) -> bool:
    return state is not None and state.actionStatus == "FINISHED"


def _error_text(state: VdaState) -> str | None:
    for e in state.errors:
        if e.errorDescription:
            return f"{e.errorType}: {e.errorDescription}"
    return state.errors[0].errorType if state.errors else None


def _identifier(value: str) -> str | None:
    cleaned = _CODE.sub("_", value)[:64]
    return cleaned if cleaned and cleaned[0].isalnum() else None


def _error_entry(code: str, level: str, text: str | None) -> ErrorEntry:
    return ErrorEntry(
        code=_identifier(code) or "error",
        level="fatal" if level == "FATAL" else "warning",
        message=(text or code or "error")[:500],
    )


def _obstacle(value: object) -> ObstacleKind:
    return value if value in get_args(ObstacleKind) else "obstacle"  # type: ignore[return-value]


def _seconds(value: object) -> float:
    try:
        seconds = float(str(value))
    except ValueError:
        return 0.0
    return min(max(seconds, 0.0), 86_400.0) if math.isfinite(seconds) else 0.0
