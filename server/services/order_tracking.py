"""Tracking orders: those the dispatcher sends (built by ``routing.orders``) and their progress.

A ride is one order: drive standalone to the pickup and dock there, tow to the
destination and undock. The dispatcher remembers which node of the order carries
the dock and which the undock action (``OrderMarks``, stored on the ride), so the
``last_node_index`` an agent reports says where the ride stands:

    index <  dock           -> to_pickup
    index == dock           -> docking (towing once the agent's mode is "towing")
    dock < index < undock   -> towing
    index == undock         -> undocking

A towing order re-sent after the agent lost its order has no dock node (dock = -1).
Return orders (``return-<robot>-<hex>``, ``server.services.homing``) belong to no
ride: the robot is idle while it drives one, and a ride order replaces it.
"""

from __future__ import annotations

import secrets
from dataclasses import dataclass

from protocol.agent_link import InstantAction, InstantActionType, Order
from protocol.hospital_map import HospitalMap
from protocol.states import RideStatus
from routing import Route
from routing import orders as link_orders
from server.db.models import Ride


@dataclass(frozen=True, slots=True)
class OrderMarks:
    """Index and id of the order's dock node and undock node (-1 / None if absent)."""

    dock_index: int
    dock_node_id: str | None
    undock_index: int
    undock_node_id: str | None


def order_marks(order: Order) -> OrderMarks:
    def find(kind: str) -> tuple[int, str | None]:
        for i, node in enumerate(order.nodes):
            if any(a.action_type == kind for a in node.actions):
                return i, node.node_id
        return -1, None

    dock_index, dock_id = find("dock")
    undock_index, undock_id = find("undock")
    return OrderMarks(dock_index, dock_id, undock_index, undock_id)


def new_order_id(kind: str, key: object) -> str:
    """A fresh order id, e.g. ``ride-17-3fa9c2``: a re-sent ride never reuses one."""
    return f"{kind}-{key}-{secrets.token_hex(3)}"


def ride_order(
    hospital: HospitalMap,
    *,
    order_id: str,
    to_pickup: Route,
    towing: Route,
    wheelchair_model: str | None,
) -> Order:
    return link_orders.ride_order(
        order_id,
        hospital=hospital,
        to_pickup=to_pickup,
        pickup=to_pickup.goal,
        towing=towing,
        destination=towing.goal,
        wheelchair_model=wheelchair_model,
    )


def towing_resume_order(hospital: HospitalMap, *, order_id: str, towing: Route) -> Order:
    """Finish a ride whose agent lost its order while towing: from its pose to the end."""
    segment = link_orders.OrderSegment(towing, "towing", towing.goal, ("undock",))
    return link_orders.build_order(order_id, [segment], hospital=hospital)


def charge_order(hospital: HospitalMap, *, order_id: str, route: Route) -> Order:
    return link_orders.charge_order(order_id, hospital=hospital, route=route, charger=route.goal)


def return_order(hospital: HospitalMap, *, order_id: str, route: Route) -> Order:
    """Back home after a ride; the robot stays idle (assignable) while it drives."""
    return link_orders.return_order(order_id, hospital=hospital, route=route, station=route.goal)


def instant_action(
    action_type: InstantActionType, *, order_id: str | None = None, reason: str | None = None
) -> InstantAction:
    return InstantAction(
        action_id=f"{action_type}-{secrets.token_hex(4)}",
        action_type=action_type,
        order_id=order_id,
        reason=reason,
    )


def ride_phase(marks: OrderMarks, node_index: int | None, *, mode: str | None) -> RideStatus | None:
    """The ride status a reported ``last_node_index`` implies (module docstring)."""
    if node_index is None:
        return None
    if node_index < marks.dock_index:
        return RideStatus.TO_PICKUP
    if node_index == marks.dock_index:
        return RideStatus.TOWING if mode == "towing" else RideStatus.DOCKING
    if marks.undock_index >= 0 and node_index >= marks.undock_index:
        return RideStatus.UNDOCKING
    return RideStatus.TOWING


def arrival_phase(marks: OrderMarks, node_id: str | None) -> RideStatus | None:
    """The ride status an ``arrived`` event at ``node_id`` implies."""
    if node_id is not None and node_id == marks.dock_node_id:
        return RideStatus.DOCKING
    if node_id is not None and node_id == marks.undock_node_id:
        return RideStatus.UNDOCKING
    return None


def set_order(ride: Ride, order: Order) -> None:
    """Make ``order`` the ride's current order, remembering its dock and undock nodes."""
    marks = order_marks(order)
    ride.order_id = order.order_id
    ride.dock_node_index, ride.dock_node_id = marks.dock_index, marks.dock_node_id
    ride.undock_node_index, ride.undock_node_id = marks.undock_index, marks.undock_node_id


def marks_of(ride: Ride) -> OrderMarks:
    return OrderMarks(
        -1 if ride.dock_node_index is None else ride.dock_node_index,
        ride.dock_node_id,
        -1 if ride.undock_node_index is None else ride.undock_node_index,
        ride.undock_node_id,
    )
