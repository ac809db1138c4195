"""TowFleet orders as VDA 5050 orders and back (``to_vda_order``, ``from_vda_order``).

A TowFleet node becomes a VDA node at the same position (``theta`` only where
the robot must face a way: stations); ``nodeDescription`` names the station.
A TowFleet edge becomes a VDA edge whose ``trajectory`` is the lane centre as a
degree-1 NURBS, ``length`` its distance, ``maxSpeed`` its limit, ``direction``
(the standard's junction choice of line-guided vehicles) the lane colour, and one
``followLane`` action (blocking NONE) the lane id, direction along the lane,
arc-length span, drive mode and turn hints, so a TowFleet agent drives exactly
the legs the dispatcher planned and reserved. Base and horizon: a node or edge
is ``released`` when the TowFleet order says so (every one, for orders without
the flag); a vehicle drives only the released base.

``from_vda_order`` reads orders written this way back into a TowFleet ``Order``
(base and horizon); ``ForeignOrder`` is raised for a VDA order without
TowFleet's lane actions (a third-party master control's), which the agent plans
on its own map instead (``robot_agent.vda5050_orders``).
"""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence
from typing import Any

from protocol.agent_link import NodeAction, NodePosition, Order, OrderEdge, OrderNode, TurnHint
from protocol.errors import TowFleetError
from protocol.vda5050.actions import FOLLOW_LANE, NODE_ACTION_FROM_VDA, NODE_ACTION_TO_VDA
from protocol.vda5050.messages import Action, ActionParameter, Edge, Node, VdaOrder, wrap_theta

StationLane = Callable[[str], tuple[str, float]]  # station -> (lane id, s on it [m])
START_SNAP_M = 3.0  # [m] a start node moves to the vehicle's last reported position within this


class ForeignOrder(TowFleetError, ValueError):
    """A VDA order without TowFleet's ``followLane`` edge actions (planned by the agent)."""


class VdaOrderError(TowFleetError, ValueError):
    """A VDA order TowFleet cannot drive; the message names the node, edge or action."""


def _released(part: object) -> bool:
    # The shared-floor work adds ``released`` (base / horizon) to TowFleet's orders.
    return bool(getattr(part, "released", True))


def _node_actions(node: OrderNode) -> list[Action]:
    out = []
    for a in node.actions:
        params = []
        if a.action_type == "dock" and a.wheelchair_model:
            params.append(ActionParameter(key="wheelchairModel", value=a.wheelchair_model))
        if a.action_type == "stop":
            params.append(ActionParameter(key="durationS", value=a.duration_s))
        out.append(
            Action(
                actionId=a.action_id,
                actionType=NODE_ACTION_TO_VDA[a.action_type],
                blockingType="HARD",
                actionParameters=params or None,
            )
        )
    return out


def _vda_node(node: OrderNode, map_id: str) -> Node:
    p = node.position
    position: dict[str, Any] = {"x": p.x_m, "y": p.y_m, "mapId": map_id}
    if p.yaw_rad is not None:
        position["theta"] = wrap_theta(p.yaw_rad)
    return Node.model_validate(
        {
            "nodeId": node.node_id,
            "sequenceId": node.sequence_id,
            "released": _released(node),
            "nodeDescription": node.station,
            "nodePosition": position,
            "actions": _node_actions(node),
        }
    )


def polyline_nurbs(points: Sequence[tuple[float, float]]) -> dict[str, Any] | None:
    """A polyline as a degree-1 NURBS: knots clamped, interior knots at the normalised
    arc length of each point (so the curve passes through every point)."""
    if len(points) < 2:
        return None
    s = [0.0]
    for (x0, y0), (x1, y1) in itertools.pairwise(points):
        s.append(s[-1] + ((x1 - x0) ** 2 + (y1 - y0) ** 2) ** 0.5)
    total = s[-1] or 1.0
    knots = [0.0, *(round(v / total, 6) for v in s), 1.0]
    knots[1], knots[-2] = 0.0, 1.0
    return {
        "degree": 1,
        "knotVector": knots,
        "controlPoints": [{"x": x, "y": y} for x, y in points],
    }


def _vda_edge(edge: OrderEdge) -> Edge:
    lane = Action(
        actionId=f"{edge.edge_id}:lane",
        actionType=FOLLOW_LANE,
        blockingType="NONE",
        actionParameters=[
            ActionParameter(key="laneId", value=edge.lane_id),
            ActionParameter(key="laneDirection", value=edge.direction),
            ActionParameter(key="startS", value=edge.start_s_m),
            ActionParameter(key="endS", value=edge.end_s_m),
            ActionParameter(key="driveMode", value=edge.drive_mode),
            ActionParameter(key="turns", value=[f"{t.s_m:.3f}:{t.turn}" for t in edge.turns]),
        ],
    )
    return Edge.model_validate(
        {
            "edgeId": edge.edge_id,
            "sequenceId": edge.sequence_id,
            "released": _released(edge),
            "startNodeId": edge.start_node_id,
            "endNodeId": edge.end_node_id,
            "maxSpeed": edge.max_speed_mps,
            "direction": edge.color,
            "length": edge.distance_m,
            "trajectory": polyline_nurbs(edge.trajectory),
            "actions": [lane],
        }
    )


def to_vda_order(
    order: Order,
    header: dict[str, object],
    *,
    map_id: str,
    start_xy: tuple[float, float] | None = None,
    from_node: int = 0,
) -> VdaOrder:
    """The VDA 5050 order of a TowFleet order (``header`` from a ``HeaderCounter``).

    ``from_node``: an order update leaves out the nodes (and their edges) before this
    index, the previous base's last node (``protocol.vda5050.updates.update_start``).

    ``start_xy``: where the vehicle reported itself last. VDA 5050 has a vehicle take a
    new order only on its first node (within the allowed deviation), so a ``start``
    node (the dispatcher's snapshot of the robot's pose) moves there, if within
    ``START_SNAP_M``; a station node never moves.
    """
    if not 0 <= from_node < len(order.nodes):
        raise ValueError(f"from_node: {from_node} is not a node index of order {order.order_id}")
    nodes = [_vda_node(n, map_id) for n in order.nodes[from_node:]]
    first = order.nodes[from_node]
    snap = start_xy is not None and from_node == 0 and first.kind == "start"
    if snap and start_xy is not None and nodes[0].nodePosition is not None:
        gap = (
            (first.position.x_m - start_xy[0]) ** 2 + (first.position.y_m - start_xy[1]) ** 2
        ) ** 0.5
        if gap <= START_SNAP_M:
            moved = nodes[0].nodePosition.model_copy(update={"x": start_xy[0], "y": start_xy[1]})
            nodes[0] = nodes[0].model_copy(update={"nodePosition": moved})
    return VdaOrder.model_validate(
        {
            **header,
            "orderId": order.order_id,
            "orderUpdateId": order.order_update_id,
            "nodes": nodes,
            "edges": [_vda_edge(e) for e in order.edges[from_node:]],
        }
    )


# -- back ---------------------------------------------------------------------------------


def _lane_of(edge: Edge) -> Action:
    for action in edge.actions:
        if action.actionType == FOLLOW_LANE:
            return action
    raise ForeignOrder(f"edges[{edge.edgeId}]: no {FOLLOW_LANE} action")


def _turns(value: object, where: str) -> list[TurnHint]:
    if value is None:
        return []
    if not isinstance(value, list):
        raise VdaOrderError(f"{where}.turns: must be a list of 'S:TURN' strings")
    hints = []
    for item in value:
        s, _, turn = str(item).partition(":")
        try:
            hints.append(TurnHint.model_validate({"s_m": float(s), "turn": turn}))
        except ValueError as exc:
            raise VdaOrderError(f"{where}.turns: {item!r} is not 'S:left|right|straight'") from exc
    return hints


def _tf_edge(edge: Edge, index: int, trajectory: list[tuple[float, float]]) -> OrderEdge:
    lane = _lane_of(edge)
    where = f"edges[{edge.edgeId}].{FOLLOW_LANE}"
    start, end = lane.param("startS"), lane.param("endS")
    try:
        return OrderEdge.model_validate(
            {
                "edge_id": edge.edgeId,
                "sequence_id": 2 * index + 1,
                "released": edge.released,
                "start_node_id": edge.startNodeId,
                "end_node_id": edge.endNodeId,
                "lane_id": lane.param("laneId"),
                "color": edge.direction or "unknown",
                "direction": lane.param("laneDirection"),
                "start_s_m": start,
                "end_s_m": end,
                "distance_m": abs(float(end) - float(start)),  # type: ignore[arg-type]
                "drive_mode": lane.param("driveMode"),
                "max_speed_mps": edge.maxSpeed,
                "turns": _turns(lane.param("turns"), where),
                "trajectory": trajectory,
            }
        )
    except (TypeError, ValueError) as exc:
        raise VdaOrderError(f"{where}: {exc}") from None


def _tf_actions(node: Node) -> list[NodeAction]:
    out = []
    for a in node.actions:
        kind = NODE_ACTION_FROM_VDA.get(a.actionType)
        if kind is None:
            raise VdaOrderError(
                f"nodes[{node.nodeId}].actions[{a.actionId}]: actionType {a.actionType!r} "
                f"is not supported (see the factsheet's agvActions)"
            )
        model = a.param("wheelchairModel")
        duration = a.param("durationS")
        out.append(
            NodeAction.model_validate(
                {
                    "action_id": a.actionId,
                    "action_type": kind,
                    "wheelchair_model": str(model) if model is not None else None,
                    "duration_s": float(duration) if isinstance(duration, int | float) else 0.0,
                }
            )
        )
    return out


def from_vda_order(order: VdaOrder, *, station_lane: StationLane) -> Order:
    """A whole TowFleet-written VDA order (``updates.stitch_update`` makes an update
    whole) as a TowFleet ``Order``: the released base, and the horizon as unreleased
    nodes and edges, at whose start the agent waits for the next update.

    Sequence ids are renumbered from 0; ``station_lane`` gives a lone station node its
    lane (no edge to read it from).
    """
    nodes = sorted(order.nodes, key=lambda n: n.sequenceId)
    edges = sorted(order.edges, key=lambda e: e.sequenceId)[: max(0, len(nodes) - 1)]
    if not nodes or not nodes[0].released:
        raise VdaOrderError("nodes: no released node (the base is empty)")
    _check_base(nodes, edges)
    tf_edges = [_tf_edge(e, i, _trajectory_points(e)) for i, e in enumerate(edges)]
    tf_nodes = []
    for i, node in enumerate(nodes):
        if node.nodePosition is None:
            raise VdaOrderError(f"nodes[{node.nodeId}].nodePosition: required by TowFleet")
        if i < len(tf_edges):
            lane, s = tf_edges[i].lane_id, tf_edges[i].start_s_m
        if i > 0:
            lane, s = tf_edges[i - 1].lane_id, tf_edges[i - 1].end_s_m
        elif not tf_edges:
            if not node.nodeDescription:
                raise VdaOrderError(f"nodes[{node.nodeId}]: a lone node must name its station")
            lane, s = station_lane(node.nodeDescription)
        station = node.nodeDescription
        kind = "station" if station else ("start" if i == 0 else "transfer")
        pos = node.nodePosition
        tf_nodes.append(
            OrderNode.model_validate(
                {
                    "node_id": node.nodeId,
                    "sequence_id": 2 * i,
                    "released": node.released,
                    "kind": kind,
                    "station": station,
                    "position": NodePosition(
                        x_m=pos.x, y_m=pos.y, yaw_rad=pos.theta, lane_id=lane, s_m=max(0.0, s)
                    ),
                    "actions": _tf_actions(node),
                }
            )
        )
    return Order(
        order_id=order.orderId,
        order_update_id=order.orderUpdateId,
        nodes=tf_nodes,
        edges=tf_edges,
    )


def _check_base(nodes: Sequence[Node], edges: Sequence[Edge]) -> None:
    """The base is a prefix (VDA 5050): no released node after a horizon one, and an
    edge released with the node it leads to."""
    for i, node in enumerate(nodes[1:], start=1):
        if node.released and not nodes[i - 1].released:
            raise VdaOrderError(f"nodes[{node.nodeId}].released: a base node after the horizon")
        if i - 1 < len(edges) and edges[i - 1].released != node.released:
            raise VdaOrderError(
                f"edges[{edges[i - 1].edgeId}].released: must equal nodes[{node.nodeId}].released"
            )


def _trajectory_points(edge: Edge) -> list[tuple[float, float]]:
    t = edge.trajectory
    if t is None or t.degree != 1:
        return []
    return [(p.x, p.y) for p in t.controlPoints]


def is_towfleet_order(order: VdaOrder) -> bool:
    """True if every edge carries TowFleet's lane action (an order TowFleet wrote)."""
    return all(any(a.actionType == FOLLOW_LANE for a in e.actions) for e in order.edges) and (
        bool(order.edges) or all(n.nodeDescription for n in order.nodes)
    )
