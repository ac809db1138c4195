"""Colour-route planning over a hospital map's lanes.

A towing leg (patient on board) leaves its pickup along the pickup's docking
yaw, never turns the chair around on a tape, and reaches its destination along
the destination's yaw (``routing.towing_search``); among such routes it prefers
the fewest turn-arounds, then lane changes, then the shortest distance. Where
none exists the refusal says which station faces which way and why no route
fits (``routing.refusals``). A robot driving alone (holonomic, it can face any
way) may use any lane and minimises D + transfer_cost_m * T (``routing.search``).
"""

from __future__ import annotations

import math
import threading
from collections import OrderedDict
from collections.abc import Callable, Collection, Iterable, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

from protocol.hospital_map import HospitalMap, StationKind
from routing.contacts import SIDE_BY_SIDE_M
from routing.errors import RouteError
from routing.graph import MERGE_M, TRANSFER_SPACING_M, Edge, LaneGraph, Node
from routing.headings import Direction, compass, direction_facing
from routing.legs import leg_spans, make_legs
from routing.refusals import TowingEnd, towing_refusal
from routing.route import Route, TurnAround
from routing.search import Path, RouteMode, path_key, shortest_path
from routing.towing_search import HeadingKey, TowingGraph, towing_path

Directions = Mapping[int, Collection[int]]  # node -> the directions of travel allowed there
Interval = tuple[str, float, float]  # a stretch of tape: lane id, s from, s to [m]

TRANSFER_COST_M = 5.0  # [m] how much longer an "any" route may be to save one lane change
MAX_OFFSET_M = 1.0  # [m] a robot farther than this from every lane cannot be routed
_CACHE_SIZE = 8  # planners kept for recently used map objects


@dataclass
class _Overlay:
    """Temporary nodes for one query (a robot's position), indices after the graph's."""

    base: int
    nodes: list[Node] = field(default_factory=list)
    edges: dict[int, list[Edge]] = field(default_factory=dict)


class RoutePlanner:
    """Builds the lane graph of ``hospital`` once; each ``plan*`` call is one Dijkstra."""

    def __init__(
        self,
        hospital: HospitalMap,
        *,
        within_m: float = SIDE_BY_SIDE_M,
        transfer_spacing_m: float = TRANSFER_SPACING_M,
    ) -> None:
        self.hospital = hospital
        self.graph = LaneGraph(hospital, within_m=within_m, transfer_spacing_m=transfer_spacing_m)
        self._kinds = {st.name: st.kind for st in hospital.stations}
        self._headings: dict[HeadingKey, float] = {}  # towing searches' memo, graph nodes only

    def plan(
        self, start: str, goal: str, *, mode: RouteMode, transfer_cost_m: float = TRANSFER_COST_M
    ) -> Route:
        """Route from station ``start`` to station ``goal``."""
        _check_options(mode, transfer_cost_m)
        source = self._station_node(start)
        target = self._station_node(goal)
        if mode == "towing":
            return self._plan_towing(start, goal)
        path = self._search({source: (0.0, 0)}, {target}, mode, transfer_cost_m, None)
        if path is None:
            raise RouteError(f"no lane connects station {start!r} to {goal!r}")
        return self._route(path, None, mode, goal)

    def plan_from_pose(
        self,
        x_m: float,
        y_m: float,
        goal: str,
        *,
        mode: RouteMode,
        transfer_cost_m: float = TRANSFER_COST_M,
        max_offset_m: float = MAX_OFFSET_M,
        yaw_rad: float | None = None,
        avoid: Sequence[Interval] = (),
    ) -> Route:
        """Route from a floor position: snap to the nearest lane, then plan to ``goal``.

        Lanes running within reach of the snapped point are also start options,
        each costing one transfer. Towing, ``yaw_rad`` is the way the chair faces
        (the route sets off that way); without it the route may set off either way.
        ``avoid``: stretches of tape (lane id, s from, s to) the route must not drive,
        blocked ones, so it goes round them over other lanes where the map allows.
        """
        _check_options(mode, transfer_cost_m)
        target = self._station_node(goal)
        overlay = self._snap(x_m, y_m, max_offset_m)
        where = f"position ({x_m:.2f}, {y_m:.2f})"
        if mode == "towing":
            return self._tow_from_pose(overlay, goal, yaw_rad, where, avoid)
        path = self._search(
            {overlay.base: (0.0, 0)}, {target}, mode, transfer_cost_m, overlay, avoid
        )
        if path is None:
            raise RouteError(f"no lane connects {where} to {goal!r}")
        return self._route(path, overlay, mode, goal)

    def can_tow(self, start: str, goal: str, *, leaving: Direction, arriving: Direction) -> bool:
        """Whether a towing route leaves station ``start`` travelling ``leaving`` along its
        lane (+1 with the lane's s) and reaches ``goal`` travelling ``arriving``, whichever
        way the two stations face: the question choosing their yaws asks
        (``routing.orientation``)."""
        source, target = self._station_node(start), self._station_node(goal)
        return self._tow({source: (leaving,)}, {target: (arriving,)}, None) is not None

    def plan_to_nearest(
        self,
        start: str,
        *,
        kind: StationKind,
        mode: RouteMode,
        transfer_cost_m: float = TRANSFER_COST_M,
    ) -> tuple[str, Route]:
        """The cheapest route from ``start`` to any station of ``kind`` (e.g. a charger)."""
        _check_options(mode, transfer_cost_m)
        source = self._station_node(start)
        names = sorted(n for n, k in self._kinds.items() if k == kind)
        if not names:
            raise RouteError(f"the map has no {kind} station")
        by_node: dict[int, str] = {}
        for name in names:
            by_node.setdefault(self.graph.station_node[name], name)
        if mode == "towing":
            first = self._end(start)
            goals = {node: (self._end(name).direction,) for node, name in by_node.items()}
            path = self._tow({first.node: (first.direction,)}, goals, None)
        else:
            path = self._search({source: (0.0, 0)}, set(by_node), mode, transfer_cost_m, None)
        if path is None:
            raise RouteError(f"no lane connects station {start!r} to any {kind} station")
        goal_node = path.steps[-1].node if path.steps else path.source
        goal = by_node[goal_node]
        return goal, self._route(path, None, mode, goal)

    # -- internals ------------------------------------------------------------------------

    def _station_node(self, name: str) -> int:
        try:
            return self.graph.station_node[name]
        except KeyError:
            known = sorted(self.graph.station_node)
            shown = ", ".join(known[:12]) + (", ..." if len(known) > 12 else "")
            raise RouteError(f"unknown station {name!r} (known: {shown or 'none'})") from None

    def _search(
        self,
        sources: dict[int, tuple[float, int]],
        targets: set[int],
        mode: RouteMode,
        transfer_cost_m: float,
        overlay: _Overlay | None,
        avoid: Sequence[Interval] = (),
    ) -> Path | None:
        return shortest_path(
            self._neighbours(overlay, avoid),
            sources,
            targets.__contains__,
            path_key(mode, transfer_cost_m),
        )

    def _neighbours(
        self, overlay: _Overlay | None, avoid: Sequence[Interval] = ()
    ) -> Callable[[int], Iterable[Edge]]:
        adjacency = self.graph.adjacency

        def neighbours(i: int) -> Iterable[Edge]:
            base = adjacency[i] if i < len(adjacency) else []
            edges = [*base, *overlay.edges.get(i, [])] if overlay else base
            return [e for e in edges if not self._avoided(i, e, overlay, avoid)] if avoid else edges

        return neighbours

    def _avoided(
        self, i: int, edge: Edge, overlay: _Overlay | None, avoid: Sequence[Interval]
    ) -> bool:
        """A lane edge overlapping an avoided stretch of its tape."""
        if edge.kind != "lane":
            return False
        a, b = self._node(i, overlay), self._node(edge.target, overlay)
        lo, hi = sorted((a.s_m, b.s_m))
        return any(lane == a.lane_id and s0 < hi and s1 > lo for lane, s0, s1 in avoid)

    def _tow(
        self,
        sources: Directions,
        goals: Directions,
        overlay: _Overlay | None,
        avoid: Sequence[Interval] = (),
    ) -> Path | None:
        """The towing search (``routing.towing_search``) from and to the given directions."""
        graph = TowingGraph(
            node=lambda i: self._node(i, overlay),
            neighbours=self._neighbours(overlay, avoid),
            geometry=self.graph.geometry,
            turnarounds=self.graph.turnaround_node,
            shared_headings=self._headings,
            shared_below=len(self.graph.nodes),
        )
        return towing_path(graph, sources, goals)

    def _end(self, name: str) -> TowingEnd:
        """Station ``name`` as a towing route's end: its node and the way its chair faces."""
        node = self._station_node(name)
        lane_id, s_m = self.graph.station_at[name]
        geo = self.graph.geometry[lane_id]
        yaw = self.hospital.station(name).pose.yaw_rad
        return TowingEnd(name, node, lane_id, s_m, direction_facing(geo, s_m, yaw), yaw)

    def _tow_from_pose(
        self,
        overlay: _Overlay,
        goal: str,
        yaw_rad: float | None,
        where: str,
        avoid: Sequence[Interval] = (),
    ) -> Route:
        base = self._node(overlay.base, overlay)
        ways: tuple[int, ...] = (1, -1)
        if yaw_rad is not None:
            ways = (direction_facing(self.graph.geometry[base.lane_id], base.s_m, yaw_rad),)
        end = self._end(goal)
        path = self._tow({overlay.base: ways}, {end.node: (end.direction,)}, overlay, avoid)
        if path is None:
            way = compass(end.heading_rad)
            raise RouteError(
                f"{goal} faces {way} along lane {end.lane_id!r}; no towing route from {where} "
                f"arrives travelling {way}",
                at="goal",
            )
        return self._route(path, overlay, "towing", goal)

    def _plan_towing(self, start: str, goal: str) -> Route:
        if start == goal:
            return Route((), 0.0, 0, "towing", goal)
        a, b = self._end(start), self._end(goal)
        path = self._tow({a.node: (a.direction,)}, {b.node: (b.direction,)}, None)
        if path is None:
            connected = self._search({a.node: (0.0, 0)}, {b.node}, "any", 0.0, None) is not None
            raise towing_refusal(
                self.graph,
                a,
                b,
                search=lambda sources, goals: self._tow(sources, goals, None) is not None,
                connected=connected,
            )
        return self._route(path, None, "towing", goal)

    def _node(self, i: int, overlay: _Overlay | None) -> Node:
        n = len(self.graph.nodes)
        return self.graph.nodes[i] if i < n or overlay is None else overlay.nodes[i - n]

    def _route(self, path: Path, overlay: _Overlay | None, mode: RouteMode, goal: str) -> Route:
        nodes = [self._node(path.source, overlay)]
        nodes += [self._node(step.node, overlay) for step in path.steps]
        spans = leg_spans(nodes, [step.kind for step in path.steps])
        legs = make_legs(self.graph.geometry, spans)
        turnarounds = tuple(
            TurnAround(n.lane_id, n.s_m, (n.x_m, n.y_m), self.graph.turnaround_node[step.node])
            for step, n in zip(path.steps, nodes[1:], strict=True)
            if step.kind == "turnaround"
        )
        return Route(legs, path.distance_m, path.transfers, mode, goal, turnarounds)

    def _snap(self, x_m: float, y_m: float, max_offset_m: float) -> _Overlay:
        if not (math.isfinite(x_m) and math.isfinite(y_m)):
            raise RouteError(f"position ({x_m}, {y_m}) is not a finite point")
        xy = np.array([x_m, y_m])
        feet = {
            gid: geo.project(xy)
            for gid, geo in self.graph.geometry.items()
            if geo.near(xy, max_offset_m)
        }
        if not feet:
            raise RouteError(
                f"position ({x_m:.2f}, {y_m:.2f}) is more than {max_offset_m} m from every lane; "
                "a robot must be near a lane to be routed"
            )
        nearest = min(feet, key=lambda gid: abs(feet[gid][0]))
        offset = abs(feet[nearest][0])
        if offset > max_offset_m:
            raise RouteError(
                f"position ({x_m:.2f}, {y_m:.2f}) is {offset:.2f} m from the nearest lane "
                f"{nearest!r}; a robot must be within {max_offset_m} m of a lane to be routed"
            )
        overlay = _Overlay(base=-1)
        overlay.base = self._entry(overlay, nearest, feet[nearest][1])
        foot = self.graph.geometry[nearest].xy(feet[nearest][1])
        for gid, geo in self.graph.geometry.items():
            if gid == nearest or not geo.near(np.array(foot), self.graph.within_m):
                continue
            gap, s, _ = geo.project(np.array(foot))
            if abs(gap) <= self.graph.within_m:
                other = self._entry(overlay, gid, s)
                overlay.edges.setdefault(overlay.base, []).append(Edge(other, "transfer", abs(gap)))
        return overlay

    def _entry(self, overlay: _Overlay, lane_id: str, s_m: float) -> int:
        """A node at (lane, s): an existing one if s is on a node, else a temporary one."""
        around = self.graph.neighbours_on_lane(lane_id, s_m)
        if len(around) == 1 and abs(self.graph.nodes[around[0]].s_m - s_m) <= MERGE_M:
            return around[0]
        index = len(self.graph.nodes) + len(overlay.nodes)
        x, y = self.graph.geometry[lane_id].xy(s_m)
        overlay.nodes.append(Node(lane_id, s_m, x, y))
        overlay.edges[index] = [Edge(i, "lane", abs(self.graph.nodes[i].s_m - s_m)) for i in around]
        return index


def _check_options(mode: RouteMode, transfer_cost_m: float) -> None:
    if mode not in ("towing", "any"):
        raise ValueError(f"mode must be 'towing' or 'any', got {mode!r}")
    if not transfer_cost_m >= 0:
        raise ValueError(f"transfer_cost_m must be >= 0, got {transfer_cost_m}")


_cache: OrderedDict[int, tuple[HospitalMap, RoutePlanner]] = OrderedDict()
_cache_lock = threading.Lock()


def planner_for(hospital: HospitalMap) -> RoutePlanner:
    """The planner of this map object, built on first use (holding the map keeps ids unique)."""
    with _cache_lock:
        hit = _cache.get(id(hospital))
        if hit is not None and hit[0] is hospital:
            _cache.move_to_end(id(hospital))
            return hit[1]
    planner = RoutePlanner(hospital)
    with _cache_lock:
        _cache[id(hospital)] = (hospital, planner)
        while len(_cache) > _CACHE_SIZE:
            _cache.popitem(last=False)
    return planner


def plan_route(
    hospital: HospitalMap,
    start: str,
    goal: str,
    *,
    mode: RouteMode,
    transfer_cost_m: float = TRANSFER_COST_M,
) -> Route:
    """Route between two stations of ``hospital`` (see ``RoutePlanner.plan``)."""
    return planner_for(hospital).plan(start, goal, mode=mode, transfer_cost_m=transfer_cost_m)


def plan_route_from_pose(
    hospital: HospitalMap,
    x_m: float,
    y_m: float,
    goal: str,
    *,
    mode: RouteMode,
    transfer_cost_m: float = TRANSFER_COST_M,
    yaw_rad: float | None = None,
) -> Route:
    """Route from a floor position to a station (see ``RoutePlanner.plan_from_pose``)."""
    return planner_for(hospital).plan_from_pose(
        x_m, y_m, goal, mode=mode, transfer_cost_m=transfer_cost_m, yaw_rad=yaw_rad
    )
