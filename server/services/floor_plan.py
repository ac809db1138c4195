"""The dispatcher's view of the floor: station checks and cached lane routes.

Wraps ``routing.RoutePlanner`` so the services speak in domain errors
(``UnknownStation``, ``RouteUnavailable``) and never plan the same station pair
twice: station-to-station routes depend only on the map, which is fixed while
the service runs.
"""

from __future__ import annotations

import math
from functools import lru_cache

from protocol.hospital_map import HospitalMap, Station
from protocol.robot import WHEELCHAIR_CATALOG
from routing import Route, RouteError, RouteMode, RoutePlanner
from server.domain.errors import InvalidRequest, RouteUnavailable, UnknownStation

POSE_GRID_M = 0.02  # [m] positions this close share a cached route distance
FLOOR_MARGIN_M = 5.0  # [m] how far beyond the floor's edge a drifting pose estimate may be


class FloorPlan:
    def __init__(self, hospital: HospitalMap, *, transfer_cost_m: float) -> None:
        self.hospital = hospital
        self.transfer_cost_m = transfer_cost_m
        self.planner = RoutePlanner(hospital)
        self._stations = {st.name: st for st in hospital.stations}
        self.chargers = sorted(st.name for st in hospital.stations if st.kind == "charger")
        self._route = lru_cache(maxsize=4096)(self._plan_uncached)
        self._pose_distance = lru_cache(maxsize=8192)(self._pose_distance_uncached)

    def station(self, name: str, *, field: str) -> Station:
        """The station called ``name``; ``UnknownStation`` names the field and the station."""
        try:
            return self._stations[name]
        except KeyError:
            raise UnknownStation(field, name, sorted(self._stations)) from None

    def off_floor(self, x_m: float, y_m: float) -> tuple[str, str] | None:
        """``(field, reason)`` if (x, y) lies more than ``FLOOR_MARGIN_M`` off the map's floor.

        The floor spans 0 .. size_m on each axis (origin at a corner); a robot reporting
        a position far beyond it does not know where it is.
        """
        size_x, size_y = self.hospital.floor.size_m
        for field, value, extent in (("x_m", x_m, size_x), ("y_m", y_m, size_y)):
            low, high = -FLOOR_MARGIN_M, extent + FLOOR_MARGIN_M
            if not low <= value <= high:
                return field, (
                    f"{value:g} m is off the floor of map {self.hospital.name!r} "
                    f"(0 .. {extent:g} m, so at most {low:g} .. {high:g} m)"
                )
        return None

    def _plan_uncached(self, start: str, goal: str, mode: RouteMode) -> Route:
        return self.planner.plan(start, goal, mode=mode, transfer_cost_m=self.transfer_cost_m)

    def route(
        self,
        start: str,
        goal: str,
        *,
        mode: RouteMode,
        start_field: str = "pickup",
        goal_field: str = "destination",
    ) -> Route:
        """Route between two known stations; ``RouteUnavailable`` (422) when none exists,
        naming the field of the station at fault (``RouteError.at``), else the goal's."""
        self.station(start, field=start_field)
        self.station(goal, field=goal_field)
        if start == goal:
            raise InvalidRequest(goal_field, f"{goal_field} is the same station as {start_field}")
        try:
            return self._route(start, goal, mode)
        except RouteError as exc:
            # a pickup whose chair faces away from every route is the pickup's fault
            field = start_field if exc.at == "start" else goal_field
            raise RouteUnavailable(field, exc.reason) from exc

    def route_from_pose(
        self, x_m: float, y_m: float, goal: str, *, mode: RouteMode, yaw_rad: float | None = None
    ) -> Route:
        """Towing, ``yaw_rad`` is the robot's heading (the way its chair faces): the route
        sets off that way, or there is none (a towed patient is never pivoted on a tape)."""
        try:
            return self.planner.plan_from_pose(
                x_m, y_m, goal, mode=mode, transfer_cost_m=self.transfer_cost_m, yaw_rad=yaw_rad
            )
        except RouteError as exc:
            raise RouteUnavailable("pose", exc.reason) from exc

    def distance_from_pose_m(self, x_m: float, y_m: float, goal: str) -> float:
        """Lane-route distance from a floor position to a station; inf if unreachable.

        Cached on the position rounded to ``POSE_GRID_M``: idle robots stand still,
        so each assignment pass re-asks the same questions.
        """
        key = (round(x_m / POSE_GRID_M), round(y_m / POSE_GRID_M), goal)
        return self._pose_distance(key)

    def _pose_distance_uncached(self, key: tuple[int, int, str]) -> float:
        try:
            route = self.route_from_pose(
                key[0] * POSE_GRID_M, key[1] * POSE_GRID_M, key[2], mode="any"
            )
        except RouteUnavailable:
            return math.inf
        return route.distance_m

    def charger_distance_m(self, station: str) -> float:
        """Distance from a station to its nearest charger along lanes; inf if none."""
        best = math.inf
        for charger in self.chargers:
            if charger == station:
                return 0.0
            try:
                best = min(best, self._route(station, charger, "any").distance_m)
            except RouteError:
                continue
        return best


def check_wheelchair_model(model: str | None) -> None:
    if model is not None and model not in WHEELCHAIR_CATALOG:
        known = ", ".join(sorted(WHEELCHAIR_CATALOG))
        raise InvalidRequest(
            "wheelchair_model", f"unknown wheelchair model {model!r} (known: {known})"
        )
