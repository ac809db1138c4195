"""Route invariants on random grids of crossing lanes (hypothesis)."""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pytest
import routing_maps as maps
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from route_checks import assert_tows_forward

from protocol.geometry import project_onto_polyline
from protocol.hospital_map import HospitalMap
from routing import Route, RouteError, RoutePlanner

ROWS = (2.0, 5.0, 8.0, 11.0, 14.0, 17.0)  # [m] where lanes may run


@st.composite
def grid_maps(draw: st.DrawFn) -> HospitalMap:
    """2-6 straight lanes along grid lines, each with one or two stations on it."""
    lanes: list[dict[str, Any]] = []
    stations: list[dict[str, Any]] = []
    n_lanes = draw(st.integers(2, 6))
    for i in range(n_lanes):
        at = draw(st.sampled_from(ROWS))
        lo = draw(st.floats(1.0, 9.0))
        hi = draw(st.floats(lo + 3.0, 19.0))
        horizontal = draw(st.booleans())
        a, b = ((lo, at), (hi, at)) if horizontal else ((at, lo), (at, hi))
        lane_id = f"l{i}"
        if any(lane["path"] == [list(a), list(b)] for lane in lanes):
            continue
        lanes.append(maps.lane(lane_id, f"c{i}", [a, b]))
        for j in range(draw(st.integers(1, 2))):
            t = draw(st.floats(0.0, 1.0))
            x, y = a[0] + t * (b[0] - a[0]), a[1] + t * (b[1] - a[1])
            yaw = 0.0 if horizontal else math.pi / 2
            stations.append(maps.station(f"st{i}-{j}", "pickup", lane_id, x, y, yaw))
    return maps.build(lanes, stations, size=(20, 20))


def _check_geometry(
    route: Route, start_xy: tuple[float, float], goal_xy: tuple[float, float]
) -> None:
    reach = 0.15 + 0.011
    hops = 0.0
    for leg, nxt in zip(route.legs, route.legs[1:], strict=False):
        hop = math.dist(leg.end_xy, nxt.start_xy)
        assert hop <= reach, f"legs {leg.lane_id} -> {nxt.lane_id} do not touch ({hop:.3f} m)"
        hops += hop
        assert leg.distance_m == abs(leg.end_s_m - leg.start_s_m)
    if route.legs:
        assert math.dist(route.legs[0].start_xy, start_xy) <= reach
        assert math.dist(route.legs[-1].end_xy, goal_xy) <= reach
    driven = sum(leg.distance_m for leg in route.legs)
    assert route.distance_m >= driven - 1e-9
    assert route.distance_m >= math.dist(start_xy, goal_xy) - 0.02


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(grid_maps(), st.data())
def test_routes_are_connected_and_modes_agree(hospital: HospitalMap, data: st.DataObject) -> None:
    planner = RoutePlanner(hospital)
    names = [s.name for s in hospital.stations]
    start = data.draw(st.sampled_from(names))
    goal = data.draw(st.sampled_from(names))
    try:
        towing = planner.plan(start, goal, mode="towing")
    except RouteError as err:
        try:
            planner.plan(start, goal, mode="any")
        except RouteError:
            assert err.reason == f"no lane connects station {start!r} to {goal!r}"
            return
        # Reachable alone but not towing: only because of the way a station faces.
        assert "faces" in err.reason or "the patient around" in err.reason, err.reason
        return
    alone = planner.plan(start, goal, mode="any", transfer_cost_m=5.0)
    s_xy = (hospital.station(start).pose.x, hospital.station(start).pose.y)
    g_xy = (hospital.station(goal).pose.x, hospital.station(goal).pose.y)
    for route in (towing, alone):
        _check_geometry(route, s_xy, g_xy)
    assert_tows_forward(planner, hospital, towing, start, goal)
    # "any" is optimal for its own objective (0.02 m slack for the tie-breaking term); towing
    # is bound to the stations' yaws, so it may need more transfers than a free route.
    assert alone.distance_m + 5.0 * alone.transfers <= (
        towing.distance_m + 5.0 * towing.transfers + 0.02
    )


@settings(max_examples=60, deadline=None)
@given(st.floats(0.0, 1.0), st.floats(-1.0, 1.0), st.floats(0.3, 3.0))
def test_fast_projection_matches_the_exact_one(t: float, offset_m: float, radius_m: float) -> None:
    hospital = maps.rounded_corner(radius_m)
    geo = RoutePlanner(hospital).graph.geometry["teal"]
    foot = geo.points[int(t * (len(geo.points) - 1))]
    xy = foot + np.array([offset_m * 0.7, -offset_m * 0.7])
    gap, s, _ = geo.project(xy)
    exact_gap, exact_s, _ = project_onto_polyline(geo.points, xy)
    assert abs(gap) == pytest.approx(abs(exact_gap), abs=1e-6)
    # Equal distance may be reached at two feet near the corner; then both must be that far.
    if abs(s - exact_s) > 1e-6:
        assert math.dist(geo.xy(s), xy) == pytest.approx(math.dist(geo.xy(exact_s), xy), abs=1e-3)
