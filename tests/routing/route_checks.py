"""What every towing route must be: read off its legs and the lanes, not the planner's states."""

from __future__ import annotations

import math

from protocol.geometry import wrap_angle
from protocol.hospital_map import HospitalMap
from routing import Leg, Route, RoutePlanner

PROBE_M = 0.05  # [m] headings are read over this much of a leg's lane
MAX_PIVOT_DEG = 100.0  # a right angle at a junction plus 10 deg of tape laid askew


def _heading(planner: RoutePlanner, leg: Leg, s_m: float) -> float:
    geo = planner.graph.geometry[leg.lane_id]
    (x0, y0), (x1, y1) = geo.xy(s_m), geo.xy(s_m + leg.direction * PROBE_M)
    return math.atan2(y1 - y0, x1 - x0)


def leaves_deg(planner: RoutePlanner, route: Route, yaw_rad: float) -> float:
    """How far (deg) the first leg's heading is from ``yaw_rad``."""
    first = route.legs[0]
    return abs(math.degrees(wrap_angle(_heading(planner, first, first.start_s_m) - yaw_rad)))


def arrives_deg(planner: RoutePlanner, route: Route, yaw_rad: float) -> float:
    """How far (deg) the last leg's heading on arrival is from ``yaw_rad``."""
    last = route.legs[-1]
    back = last.end_s_m - last.direction * PROBE_M
    return abs(math.degrees(wrap_angle(_heading(planner, last, back) - yaw_rad)))


def pivots_deg(planner: RoutePlanner, route: Route) -> list[float]:
    """The heading change (deg) at every hand-over from one leg to the next."""
    out = []
    for leg, nxt in zip(route.legs, route.legs[1:], strict=False):
        h_in = _heading(planner, leg, leg.end_s_m - leg.direction * PROBE_M)
        h_out = _heading(planner, nxt, nxt.start_s_m)
        out.append(abs(math.degrees(wrap_angle(h_out - h_in))))
    return out


def assert_tows_forward(
    planner: RoutePlanner, hospital: HospitalMap, route: Route, start: str, goal: str
) -> None:
    """Leaves along the start's yaw, arrives along the goal's, never reverses on a tape."""
    if not route.legs:
        return
    assert leaves_deg(planner, route, hospital.station(start).pose.yaw_rad) < 10.0
    assert arrives_deg(planner, route, hospital.station(goal).pose.yaw_rad) < 10.0
    turned = {(t.lane_id, round(t.s_m, 3)) for t in route.turnarounds}
    for (leg, nxt), pivot in zip(
        zip(route.legs, route.legs[1:], strict=False), pivots_deg(planner, route), strict=True
    ):
        if (leg.lane_id, round(leg.end_s_m, 3)) in turned:
            continue  # a marked turn-around area: the half turn is the point
        assert pivot <= MAX_PIVOT_DEG, f"{leg.lane_id} -> {nxt.lane_id}: pivot {pivot:.0f} deg"
        assert not (leg.lane_id == nxt.lane_id and leg.direction != nxt.direction)
