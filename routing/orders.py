"""Agent-link orders from planned routes.

An order is a chain node - edge - node - ... (VDA 5050): one edge per route leg,
a ``transfer`` node where one leg hands over to the next lane, and a
``station`` node with its actions (dock, undock, charge) where a segment ends.
A ride is two segments: drive alone to the pickup and dock, tow to the
destination and undock. A return order is one segment with no action: drive
alone back to the depot (or a parking station) after the undock.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from protocol.agent_link import (
    DriveMode,
    NodeAction,
    NodeActionType,
    NodePosition,
    Order,
    OrderEdge,
    OrderNode,
    TurnHint,
)
from protocol.hospital_map import HospitalMap
from routing import Leg, Route, planner_for
from routing.graph import LaneGeometry

TRAJECTORY_STEP_M = 0.25  # [m] spacing of the lane points sent with each edge


@dataclass(frozen=True)
class OrderSegment:
    """Drive ``route`` in ``drive_mode``, ending at ``station`` with ``actions`` there."""

    route: Route
    drive_mode: DriveMode
    station: str
    actions: tuple[NodeActionType, ...] = ()
    wheelchair_model: str | None = None


def edge_trajectory(geo: LaneGeometry, leg: Leg) -> list[tuple[float, float]]:
    """Lane centre points from the leg's start to its end, about every 0.25 m (mm rounded)."""
    n = max(2, int(np.ceil(leg.distance_m / TRAJECTORY_STEP_M)) + 1)
    s = np.linspace(leg.start_s_m, leg.end_s_m, n)
    x = np.interp(s, geo.s_m, geo.points[:, 0])
    y = np.interp(s, geo.s_m, geo.points[:, 1])
    return [(round(float(a), 3), round(float(b), 3)) for a, b in zip(x, y, strict=True)]


class _OrderBuilder:
    def __init__(self, hospital: HospitalMap, order_id: str) -> None:
        self.hospital = hospital
        self.order_id = order_id
        self.geometry = planner_for(hospital).graph.geometry
        self.nodes: list[OrderNode] = []
        self.edges: list[OrderEdge] = []

    def add_node(self, kind: str, position: NodePosition, station: str | None = None) -> str:
        node_id = f"n{len(self.nodes)}"
        self.nodes.append(
            OrderNode.model_validate(
                {
                    "node_id": node_id,
                    "sequence_id": 2 * len(self.nodes),
                    "kind": kind,
                    "station": station,
                    "position": position,
                }
            )
        )
        return node_id

    def leg_end(self, leg: Leg) -> NodePosition:
        return NodePosition(
            x_m=leg.end_xy[0], y_m=leg.end_xy[1], lane_id=leg.lane_id, s_m=max(0.0, leg.end_s_m)
        )

    def station_position(self, name: str) -> NodePosition:
        st = self.hospital.station(name)
        s_m = planner_for(self.hospital).graph.station_at[name][1]
        return NodePosition(
            x_m=st.pose.x, y_m=st.pose.y, yaw_rad=st.pose.yaw_rad, lane_id=st.lane, s_m=s_m
        )

    def add_edge(self, leg: Leg, drive_mode: DriveMode, start: str, end: str) -> None:
        self.edges.append(
            OrderEdge(
                edge_id=f"e{len(self.edges)}",
                sequence_id=2 * len(self.edges) + 1,
                start_node_id=start,
                end_node_id=end,
                lane_id=leg.lane_id,
                color=leg.color,
                direction=leg.direction,
                start_s_m=max(0.0, leg.start_s_m),
                end_s_m=max(0.0, leg.end_s_m),
                distance_m=leg.distance_m,
                drive_mode=drive_mode,
                turns=[TurnHint(s_m=t.s_m, turn=t.turn) for t in leg.turns],
                trajectory=edge_trajectory(self.geometry[leg.lane_id], leg),
            )
        )

    def add_actions(self, segment: OrderSegment) -> None:
        last = self.nodes[-1]
        first = len([a for n in self.nodes for a in n.actions])
        actions = [
            NodeAction(
                action_id=f"{self.order_id}:a{first + i}",
                action_type=kind,
                wheelchair_model=segment.wheelchair_model if kind == "dock" else None,
            )
            for i, kind in enumerate(segment.actions)
        ]
        self.nodes[-1] = last.model_copy(update={"actions": [*last.actions, *actions]})


def build_order(
    order_id: str,
    segments: Sequence[OrderSegment],
    *,
    hospital: HospitalMap,
    order_update_id: int = 0,
) -> Order:
    """One order driving the segments in turn (an empty route: already at its station)."""
    if not segments:
        raise ValueError("an order needs at least one segment")
    b = _OrderBuilder(hospital, order_id)
    for segment in segments:
        legs = segment.route.legs
        if not b.nodes:
            if legs:
                first = legs[0]
                b.add_node(
                    "start",
                    NodePosition(
                        x_m=first.start_xy[0],
                        y_m=first.start_xy[1],
                        lane_id=first.lane_id,
                        s_m=max(0.0, first.start_s_m),
                    ),
                )
            else:
                b.add_node("station", b.station_position(segment.station), segment.station)
        for i, leg in enumerate(legs):
            start = b.nodes[-1].node_id
            if i == len(legs) - 1:
                end = b.add_node("station", b.station_position(segment.station), segment.station)
            else:
                end = b.add_node("transfer", b.leg_end(leg))
            b.add_edge(leg, segment.drive_mode, start, end)
        b.add_actions(segment)
    return Order(order_id=order_id, order_update_id=order_update_id, nodes=b.nodes, edges=b.edges)


def with_base(order: Order, released_edges: int, *, order_update_id: int) -> Order:
    """``order`` with its base set (VDA 5050): edges ``0 .. released_edges - 1`` and the
    nodes they lead to are released, the rest is horizon the robot must not drive yet."""
    if not 0 <= released_edges <= len(order.edges):
        raise ValueError(f"released_edges: {released_edges} is not in 0..{len(order.edges)}")
    nodes = [
        n.model_copy(update={"released": i <= released_edges}) for i, n in enumerate(order.nodes)
    ]
    edges = [
        e.model_copy(update={"released": k < released_edges}) for k, e in enumerate(order.edges)
    ]
    return Order(order_id=order.order_id, order_update_id=order_update_id, nodes=nodes, edges=edges)


def ride_order(
    order_id: str,
    *,
    hospital: HospitalMap,
    to_pickup: Route,
    pickup: str,
    towing: Route,
    destination: str,
    wheelchair_model: str | None = None,
    order_update_id: int = 0,
) -> Order:
    """Drive alone to ``pickup`` and dock, tow to ``destination`` and undock."""
    return build_order(
        order_id,
        [
            OrderSegment(to_pickup, "standalone", pickup, ("dock",), wheelchair_model),
            OrderSegment(towing, "towing", destination, ("undock",)),
        ],
        hospital=hospital,
        order_update_id=order_update_id,
    )


def charge_order(order_id: str, *, hospital: HospitalMap, route: Route, charger: str) -> Order:
    """Drive alone to ``charger`` and start charging there."""
    return build_order(
        order_id, [OrderSegment(route, "standalone", charger, ("charge",))], hospital=hospital
    )


def return_order(order_id: str, *, hospital: HospitalMap, route: Route, station: str) -> Order:
    """Drive alone back to ``station`` (the depot, or a free parking spot) and stop there."""
    return build_order(
        order_id, [OrderSegment(route, "standalone", station, ())], hospital=hospital
    )
