"""Rules on the lane graph: ``unreachable-station`` and ``towing-yaw``.

``unreachable-station``: the lane graph (``routing.graph.LaneGraph``, tapes joined
where they come within 0.15 m) falls into connected parts. A station whose part
holds no depot or charger is never visited (robots start and recharge there), a
pickup whose part holds no destination has nowhere to tow to, a destination whose
part holds no pickup is never towed to. Each is a warning, not an error: no ride
the dispatcher starts fails on the floor because of it (it refuses the ride with
a reason, ``RouteError``, or no robot takes it). A floor of several separate
parts, each with its robots, is fine.

``towing-yaw``: a towing robot does not turn round on a tape. The dispatcher tows
along ``plan_route(..., mode="towing")``, which only plans routes that leave the
pickup the way its chair faces and arrive at the destination along its docking yaw
(``routing.towing_search``); between stations of one connected part it refuses a
pair it cannot route so, naming the station at fault (``RouteError.at``). Each
such refusal, and any planned route whose end headings still differ from the
stations' yaws by more than ``towing_yaw_tolerance_rad``, is an error naming the
stations at the other end.
"""

from __future__ import annotations

import math
from collections import deque

from protocol.hospital_map import HospitalMap, Station, angle_between
from routing.errors import RouteError
from routing.graph import LaneGeometry, LaneGraph
from routing.legs import travel_heading
from routing.map_check.problems import CheckLimits, Problem, Where
from routing.planner import RoutePlanner
from routing.route import Leg

SHOWN_NAMES = 4  # stations named in a message before "and N more"
HEADING_PROBE_M = 0.1  # [m] into a leg where its departure or arrival heading is taken


def components(graph: LaneGraph) -> list[int]:
    """The connected part of every graph node, numbered from 0."""
    part = [-1] * len(graph.nodes)
    label = -1
    for start in range(len(graph.nodes)):
        if part[start] >= 0:
            continue
        label += 1
        part[start] = label
        todo = deque([start])
        while todo:
            for edge in graph.adjacency[todo.popleft()]:
                if part[edge.target] < 0:
                    part[edge.target] = label
                    todo.append(edge.target)
    return part


def unreachable_problems(hospital: HospitalMap, planner: RoutePlanner) -> list[Problem]:
    """A warning for each station its part of the lane graph cannot serve (module docstring)."""
    graph = planner.graph
    part = components(graph)
    of = {st.name: part[graph.station_node[st.name]] for st in hospital.stations}
    kinds: dict[int, set[str]] = {}
    for st in hospital.stations:
        kinds.setdefault(of[st.name], set()).add(st.kind)
    out = []
    for st in hospital.stations:
        here = kinds[of[st.name]]
        missing = [
            (what, then)
            for what, then, present in (
                ("no depot or charger", "no robot comes to it", here & {"depot", "charger"}),
                (
                    "no destination",
                    "the dispatcher refuses its rides",
                    st.kind != "pickup" or "destination" in here,
                ),
                ("no pickup", "no ride goes to it", st.kind != "destination" or "pickup" in here),
            )
            if not present
        ]
        if not missing:
            continue
        lanes = sorted({graph.nodes[i].lane_id for i, p in enumerate(part) if p == of[st.name]})
        message = (
            f"{st.kind} {st.name!r} cannot be served: the tapes that reach it "
            f"({', '.join(lanes)}) lead to {' and '.join(w for w, _ in missing)}, so "
            f"{' and '.join(t for _, t in missing)}"
        )
        where = Where(station=st.name, lanes=(st.lane,), point=(st.pose.x, st.pose.y))
        out.append(Problem("unreachable-station", "warning", where, message))
    return out


def towing_problems(
    hospital: HospitalMap, planner: RoutePlanner, limits: CheckLimits
) -> list[Problem]:
    kinds: dict[str, list[Station]] = {"pickup": [], "destination": []}
    for st in hospital.stations:
        if st.kind in kinds:
            kinds[st.kind].append(st)
    leaves_back: dict[str, list[str]] = {}  # pickup -> destinations its routes leave backwards
    arrives_back: dict[str, list[str]] = {}  # destination -> pickups whose routes arrive so
    part = components(planner.graph)
    node = planner.graph.station_node
    for pickup in kinds["pickup"]:
        for goal in kinds["destination"]:
            try:
                legs = planner.plan(pickup.name, goal.name, mode="towing").legs
            except RouteError as exc:
                if part[node[pickup.name]] != part[node[goal.name]]:
                    continue  # not joined: a ride the dispatcher refuses (unreachable-station)
                at_fault = arrives_back if exc.at == "goal" else leaves_back
                station, other = (goal, pickup) if exc.at == "goal" else (pickup, goal)
                at_fault.setdefault(station.name, []).append(other.name)
                continue
            if not legs:
                continue
            geo = planner.graph.geometry
            leave = _heading(geo[legs[0].lane_id], legs[0], at_start=True)
            arrive = _heading(geo[legs[-1].lane_id], legs[-1], at_start=False)
            if angle_between(leave, pickup.pose.yaw_rad) > limits.towing_yaw_tolerance_rad:
                leaves_back.setdefault(pickup.name, []).append(goal.name)
            if angle_between(arrive, goal.pose.yaw_rad) > limits.towing_yaw_tolerance_rad:
                arrives_back.setdefault(goal.name, []).append(pickup.name)
    out = []
    for st in hospital.stations:
        if st.name in leaves_back:
            message = (
                f"pickup {st.name!r} faces {_deg(st.pose.yaw_rad)}, but no towing route to "
                f"{_names(leaves_back[st.name])} leaves it that way: a towing robot cannot "
                "turn round on a tape; face the pickup the way its rides leave, or mark a "
                "turn-around on the way"
            )
            out.append(_problem(st, message))
        if st.name in arrives_back:
            message = (
                f"destination {st.name!r} faces {_deg(st.pose.yaw_rad)}, but no towing route "
                f"from {_names(arrives_back[st.name])} arrives heading that way: a towing "
                "robot cannot turn round on a tape to dock; face it the way rides arrive, or "
                "mark a turn-around on the way"
            )
            out.append(_problem(st, message))
    return out


def _heading(geo: LaneGeometry, leg: Leg, *, at_start: bool) -> float:
    """Travel heading ``HEADING_PROBE_M`` into the leg from its start (or back from its
    end): a leg that starts or ends on a corner vertex takes the heading it drives."""
    probe = min(HEADING_PROBE_M, leg.distance_m / 2)
    s = leg.start_s_m + leg.direction * probe if at_start else leg.end_s_m - leg.direction * probe
    return travel_heading(geo, s, leg.direction)


def _problem(st: Station, message: str) -> Problem:
    where = Where(station=st.name, lanes=(st.lane,), point=(st.pose.x, st.pose.y))
    return Problem("towing-yaw", "error", where, message)


def _deg(yaw_rad: float) -> str:
    return f"{math.degrees(yaw_rad):.0f} deg"


def _names(names: list[str]) -> str:
    shown = ", ".join(repr(n) for n in names[:SHOWN_NAMES])
    more = len(names) - SHOWN_NAMES
    return shown + (f" and {more} more" if more > 0 else "")
