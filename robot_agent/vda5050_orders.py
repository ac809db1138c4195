"""Orders from another vendor's master control, driven on TowFleet's own lanes.

A VDA 5050 order written by TowFleet carries its lanes (``followLane`` edge
actions, ``protocol.vda5050.orders``). One from a third-party master control
names only node positions, as the standard lets it: the robot then plans its
lane legs itself on its map. Each released node must be a station of the map
(by ``nodeId``, by ``nodeDescription``, or by position within its allowed
deviation, 0.5 m by default), and so must each horizon node; the first is where
the robot stands. Between
stations the robot drives alone, or tows once a ``dock`` (or ``pick``) action
has run and until an ``undock`` (``drop``). The plan becomes one TowFleet
order whose station nodes keep the VDA node ids' places (``node_ids``) and
whose actions keep the VDA action ids, so the state reports what was asked.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

from protocol.agent_link import Order, Pose
from protocol.hospital_map import HospitalMap
from protocol.link_parts import DriveMode, NodeActionType
from protocol.vda5050.actions import NODE_ACTION_FROM_VDA
from protocol.vda5050.messages import Node, VdaOrder
from protocol.vda5050.orders import VdaOrderError
from routing import RouteError, plan_route, plan_route_from_pose
from routing.orders import OrderSegment, build_order, with_base

DEFAULT_DEVIATION_M = 0.5  # [m] the standard's lib default when allowedDeviationXY is 0 or absent


def _station_of(node: Node, hospital: HospitalMap) -> str:
    names = {s.name for s in hospital.stations}
    if node.nodeId in names:
        return node.nodeId
    if node.nodeDescription in names:
        return str(node.nodeDescription)
    pos = node.nodePosition
    if pos is None:
        raise VdaOrderError(f"nodes[{node.nodeId}]: neither a station name nor a nodePosition")
    reach = pos.allowedDeviationXY or DEFAULT_DEVIATION_M
    best = min(hospital.stations, key=lambda s: math.hypot(s.pose.x - pos.x, s.pose.y - pos.y))
    gap = math.hypot(best.pose.x - pos.x, best.pose.y - pos.y)
    if gap > reach:
        raise VdaOrderError(
            f"nodes[{node.nodeId}].nodePosition: ({pos.x:.2f}, {pos.y:.2f}) is {gap:.2f} m "
            f"from the nearest station {best.name!r} (allowed {reach:.2f} m)"
        )
    return best.name


def _actions(node: Node) -> tuple[tuple[NodeActionType, str], ...]:
    out = []
    for a in node.actions:
        kind = NODE_ACTION_FROM_VDA.get(a.actionType)
        if kind is None:
            raise VdaOrderError(
                f"nodes[{node.nodeId}].actions[{a.actionId}]: actionType {a.actionType!r} is "
                "not supported (the factsheet lists agvActions)"
            )
        out.append((kind, a.actionId))
    return tuple(out)


def plan_foreign_order(
    order: VdaOrder, hospital: HospitalMap, pose: Pose
) -> tuple[Order, dict[str, str]]:
    """The TowFleet order driving a third-party order, and its node map: the base
    released, the horizon planned but not (the robot waits at the base's end for the
    update that releases more)."""
    nodes = sorted(order.nodes, key=lambda n: n.sequenceId)
    base_nodes = sum(1 for n in nodes if n.released)
    if base_nodes < 2:
        raise VdaOrderError("nodes: a third-party order needs at least two released nodes")
    stations = [_station_of(n, hospital) for n in nodes]
    towing = False
    segments: list[OrderSegment] = []
    action_ids: list[str] = []
    for i in range(1, len(nodes)):
        acts = _actions(nodes[i])
        mode: DriveMode = "towing" if towing else "standalone"
        try:
            if i == 1:
                route = plan_route_from_pose(
                    hospital, pose.x_m, pose.y_m, stations[1], mode="towing" if towing else "any",
                    yaw_rad=pose.yaw_rad,
                )  # fmt: skip
            else:
                route = plan_route(hospital, stations[i - 1], stations[i],
                                   mode="towing" if towing else "any")  # fmt: skip
        except RouteError as exc:
            raise VdaOrderError(f"nodes[{nodes[i].nodeId}]: no route: {exc}") from exc
        segments.append(OrderSegment(route, mode, stations[i], tuple(k for k, _ in acts)))
        action_ids += [a for _, a in acts]
        for kind, _ in acts:
            towing = {"dock": True, "undock": False}.get(kind, towing)
    if nodes[0].actions:
        raise VdaOrderError(f"nodes[{nodes[0].nodeId}].actions: actions at the start node "
                            "are not supported; send them as instant actions")  # fmt: skip
    update_id = min(order.orderUpdateId, 2**31 - 1)
    try:
        built = build_order(order.orderId, segments, hospital=hospital, order_update_id=update_id)
        if base_nodes < len(nodes):
            base = build_order(order.orderId, segments[: base_nodes - 1], hospital=hospital)
            built = with_base(built, len(base.edges), order_update_id=update_id)
    except ValueError as exc:  # e.g. a drop where no chair was picked
        raise VdaOrderError(f"nodes: {exc}") from None
    return _renamed(built, nodes, action_ids)


def _renamed(
    built: Order, nodes: Sequence[Node], action_ids: list[str]
) -> tuple[Order, dict[str, str]]:
    """Built actions get the VDA action ids; station nodes map to the VDA nodes in turn."""
    ids = iter(action_ids)
    new_nodes = []
    for node in built.nodes:
        acts = [a.model_copy(update={"action_id": next(ids)}) for a in node.actions]
        new_nodes.append(node.model_copy(update={"actions": acts}))
    node_ids = {built.nodes[0].node_id: nodes[0].nodeId}
    station_nodes = [n for n in built.nodes[1:] if n.kind == "station"]
    for tf, vda in zip(station_nodes, nodes[1:], strict=False):
        node_ids[tf.node_id] = vda.nodeId
    return built.model_copy(update={"nodes": new_nodes}), node_ids
