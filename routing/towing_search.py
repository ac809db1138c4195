"""Dijkstra over (node, direction of travel) states: towing routes that keep the chair going forward.

A towed chair is pulled forward (DESIGN.md: the robot sits at +l_v in the
chair's frame W, towing along robot +x = W's +x), so the direction it travels
is the direction it faces: it leaves a pickup along the pickup's docking yaw and
must reach a destination along the destination's. On a lane it can only go on
the way it is going: reversing along a tape means pivoting the patient half a
turn. So a state is (n, d, r, rolling): node n, travelling d (+1 with the
lane's s, -1 against it), r the (node, direction) the chair last drove into
along a lane or started from, h_r its heading there, and whether it has driven
yet. Moves:

- along a lane edge n -> m, only if s_m - s_n has the sign of d; r := (m, d);
- a transfer n -> m onto lane B, in every direction d' whose departure heading
  h' on B stays within ``MAX_TOW_PIVOT_RAD`` of h_r: |wrap(h' - h_r)| <= 100 deg.
  A parallel tape keeps the world heading (so d' depends on B's orientation);
  a junction pivots the chair about its axle, up to a right angle. Keeping r
  through chains of transfers means two quarter pivots in a row can never add
  up to a U-turn. Before the chair has driven (at the pickup, or where a
  resumed tow starts) the agent does not pivot, so a transfer there must keep
  the heading: |wrap(h' - h_r)| <= ``STEP_ACROSS_MAX_RAD``;
- at a node of a marked turn-around area: d := -d, r := (n, -d).

A goal state is a goal node, an allowed direction there, and h_r within
``STEP_ACROSS_MAX_RAD`` of the arrival heading: the chair reaches the station
facing its way rather than pivoting onto its lane at the very end (the agent
stops at the station, it does not pivot there).

Labels are (U, T, D, L): turn-arounds, transfers, distance, lateness
(``routing.search``); key = (U, T, D + eps * L), lexicographic and monotone
under every move, so the greedy settling stays exact. A turn-around is taken
only when no route without one exists.
"""

from __future__ import annotations

import heapq
import math
from collections.abc import Callable, Collection, Iterable, Iterator, Mapping
from dataclasses import dataclass, field

from protocol.geometry import wrap_angle
from routing.graph import Edge, LaneGeometry, Node
from routing.headings import arrival_heading, departure_heading
from routing.search import LATENESS_WEIGHT, Path, PathStep

MAX_TOW_PIVOT_RAD = math.radians(100.0)  # [rad] a right angle plus 10 deg of tape laid askew
STEP_ACROSS_MAX_RAD = math.radians(30.0)  # [rad] a heading change below this is no pivot


# (node, direction, ref node, ref direction, rolling): the module docstring's (n, d, r, rolling)
State = tuple[int, int, int, int, bool]
# (turn-arounds, transfers, distance [m], lateness [m]) and its ordering key (U, T, D + eps L)
Label = tuple[int, int, float, float]
Key = tuple[int, int, float]


def _key(label: Label) -> Key:
    return (label[0], label[1], label[2] + LATENESS_WEIGHT * label[3])


HeadingKey = tuple[int, int, bool]  # (node, direction, arriving)


@dataclass
class TowingGraph:
    """What the search reads: node positions, their edges, lane shapes, turn-around nodes.

    Headings at nodes are memoised: nodes below ``shared_below`` (the lane graph's own)
    in ``shared_headings``, which may outlive the search; others (a query's temporary
    nodes) only for this search.
    """

    node: Callable[[int], Node]
    neighbours: Callable[[int], Iterable[Edge]]
    geometry: Mapping[str, LaneGeometry]
    turnarounds: Collection[int]
    shared_headings: dict[HeadingKey, float] = field(default_factory=dict)
    shared_below: int = 0
    _own: dict[HeadingKey, float] = field(default_factory=dict)

    def heading(self, node: int, direction: int, *, arriving: bool) -> float:
        """``arrival_heading`` / ``departure_heading`` of ``routing.headings`` at a node."""
        memo = self.shared_headings if node < self.shared_below else self._own
        key = (node, direction, arriving)
        if key not in memo:
            n = self.node(node)
            at = arrival_heading if arriving else departure_heading
            memo[key] = at(self.geometry[n.lane_id], n.s_m, direction)
        return memo[key]


def towing_path(
    g: TowingGraph,
    sources: Mapping[int, Collection[int]],
    goals: Mapping[int, Collection[int]],
) -> Path | None:
    """Cheapest forward-only path from a source state to a goal state, or None.

    ``sources`` and ``goals`` map a node to the directions allowed there (a
    station's one, or both where the heading is free).
    """
    best: dict[State, Key] = {}
    came_from: dict[State, tuple[State, PathStep] | None] = {}
    heap: list[tuple[Key, int, Label, State, State | None, PathStep | None]] = []
    for node, directions in sources.items():
        for d in directions:
            state: State = (node, d, node, d, False)
            label: Label = (0, 0, 0.0, 0.0)
            best[state] = _key(label)
            heap.append((_key(label), len(heap), label, state, None, None))
    heapq.heapify(heap)
    counter = len(heap)
    while heap:
        _, _, label, state, parent, step = heapq.heappop(heap)
        if state in came_from:
            continue
        came_from[state] = None if parent is None or step is None else (parent, step)
        if _arrived(g, state, goals):
            return _unwind(came_from, state, label)
        for nxt, step2, label2 in _moves(g, state, label):
            if nxt in came_from:
                continue
            k2 = _key(label2)
            old = best.get(nxt)
            if old is None or k2 < old:
                best[nxt] = k2
                heapq.heappush(heap, (k2, counter, label2, nxt, state, step2))
                counter += 1
    return None


def _arrived(g: TowingGraph, state: State, goals: Mapping[int, Collection[int]]) -> bool:
    node, d, ref_node, ref_d, _ = state
    if d not in goals.get(node, ()):
        return False
    heading = g.heading(node, d, arriving=True)
    ref_heading = g.heading(ref_node, ref_d, arriving=True)
    return abs(wrap_angle(heading - ref_heading)) <= STEP_ACROSS_MAX_RAD


def _moves(g: TowingGraph, state: State, label: Label) -> Iterator[tuple[State, PathStep, Label]]:
    node, d, ref_node, ref_d, rolling = state
    turns, transfers, distance_m, lateness_m = label
    s_here = g.node(node).s_m
    ref_heading = g.heading(ref_node, ref_d, arriving=True)
    max_turn = MAX_TOW_PIVOT_RAD if rolling else STEP_ACROSS_MAX_RAD
    for edge in g.neighbours(node):
        target = edge.target
        if edge.kind == "lane":
            if (g.node(target).s_m - s_here) * d > 0:
                driven = (turns, transfers, distance_m + edge.distance_m, lateness_m)
                step = PathStep(target, "lane", edge.distance_m)
                yield (target, d, target, d, True), step, driven
            continue
        stepped = (turns, transfers + 1, distance_m + edge.distance_m, lateness_m + distance_m)
        for d2 in (1, -1):
            turn = wrap_angle(g.heading(target, d2, arriving=False) - ref_heading)
            if abs(turn) <= max_turn:
                step = PathStep(target, "transfer", edge.distance_m)
                yield (target, d2, ref_node, ref_d, rolling), step, stepped
    if node in g.turnarounds:
        turned = (turns + 1, transfers, distance_m, lateness_m)
        yield (node, -d, node, -d, True), PathStep(node, "turnaround", 0.0), turned


def _unwind(
    came_from: dict[State, tuple[State, PathStep] | None], goal: State, label: Label
) -> Path:
    steps: list[PathStep] = []
    state = goal
    while (link := came_from[state]) is not None:
        parent, step = link
        steps.append(step)
        state = parent
    return Path(state[0], tuple(reversed(steps)), label[2], label[1])
