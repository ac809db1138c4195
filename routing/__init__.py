"""Colour-route planning: the map's lanes as a graph, routes as legs of one colour each.

::

    from routing import plan_route, RouteError
    route = plan_route(hospital, "Lobby", "Radiology", mode="towing")
    [(leg.color, round(leg.distance_m, 2)) for leg in route.legs]
"""

from __future__ import annotations

from routing.errors import RouteError
from routing.orientation import Orientation, orient_for_towing
from routing.planner import (
    RoutePlanner,
    plan_route,
    plan_route_from_pose,
    planner_for,
)
from routing.route import Leg, Route, TurnAround, TurnHint, TurnKind
from routing.search import RouteMode

__all__ = [
    "Leg",
    "Orientation",
    "Route",
    "RouteError",
    "RouteMode",
    "RoutePlanner",
    "TurnAround",
    "TurnHint",
    "TurnKind",
    "orient_for_towing",
    "plan_route",
    "plan_route_from_pose",
    "planner_for",
]
