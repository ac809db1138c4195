"""Dijkstra over the lane graph with a two-part additive cost.

Every path has a distance D (metres driven) and a transfer count T. The search
orders labels by a key that is monotone under adding an edge:

- ``towing``: key = (T, D + eps * L), lexicographic: fewest transfers, then distance.
- ``any``:    key = (D + c * T + eps * L, T), one scalar with c = ``transfer_cost_m``.

L ("lateness") sums the distance already driven at each transfer. Along a
bundle of parallel tapes every transfer point gives the same D, so the tiny
eps * L breaks the tie toward stepping across as early as possible (the
robot is on the lane it needs for longer). A transfer's increment eps * D
grows with D, so a cheaper label stays cheaper after any edge and Dijkstra's
greedy settling is still exact.
"""

from __future__ import annotations

import heapq
from collections.abc import Callable, Iterable, Mapping
from dataclasses import dataclass
from typing import Literal

from routing.graph import Edge

RouteMode = Literal["towing", "any"]
StepKind = Literal["lane", "transfer", "turnaround"]
LATENESS_WEIGHT = 1e-3  # [m/m] a transfer 10 m later costs 1 cm: only ever breaks near-ties

Key = tuple[float, float]


@dataclass(frozen=True, slots=True)
class PathStep:
    """One edge taken: arrive at ``node`` over an edge of ``kind``."""

    node: int
    kind: StepKind
    distance_m: float


@dataclass(frozen=True, slots=True)
class Path:
    source: int
    steps: tuple[PathStep, ...]
    distance_m: float
    transfers: int


@dataclass(frozen=True, slots=True)
class _Label:
    distance_m: float
    transfers: int
    lateness_m: float


def path_key(mode: RouteMode, transfer_cost_m: float) -> Callable[[float, int, float], Key]:
    """The ordering key of a label (D, T, L) (module docstring)."""
    if mode == "towing":
        return lambda d, t, late: (float(t), d + LATENESS_WEIGHT * late)
    return lambda d, t, late: (d + transfer_cost_m * t + LATENESS_WEIGHT * late, float(t))


def shortest_path(
    neighbours: Callable[[int], Iterable[Edge]],
    sources: Mapping[int, tuple[float, int]],
    is_goal: Callable[[int], bool],
    key: Callable[[float, int, float], Key],
) -> Path | None:
    """Cheapest path from any source (with its starting D, T) to the first goal settled."""
    best: dict[int, Key] = {}
    came_from: dict[int, tuple[int, PathStep] | None] = {}
    # (key, tie-breaker, label, node, parent, step): the counter keeps entries comparable.
    heap: list[tuple[Key, int, _Label, int, int, PathStep | None]] = []
    for node, (d0, t0) in sources.items():
        best[node] = key(d0, t0, 0.0)
        heapq.heappush(heap, (best[node], len(heap), _Label(d0, t0, 0.0), node, -1, None))
    counter = len(heap)
    while heap:
        _, _, label, node, parent, step = heapq.heappop(heap)
        if node in came_from:
            continue
        came_from[node] = None if step is None else (parent, step)
        if is_goal(node):
            return _unwind(came_from, node, label)
        for edge in neighbours(node):
            if edge.target in came_from:
                continue
            nxt = _extend(label, edge)
            k2 = key(nxt.distance_m, nxt.transfers, nxt.lateness_m)
            if k2 < best.get(edge.target, (float("inf"), float("inf"))):
                best[edge.target] = k2
                step2 = PathStep(edge.target, edge.kind, edge.distance_m)
                heapq.heappush(heap, (k2, counter, nxt, edge.target, node, step2))
                counter += 1
    return None


def _extend(label: _Label, edge: Edge) -> _Label:
    if edge.kind == "transfer":
        return _Label(
            label.distance_m + edge.distance_m,
            label.transfers + 1,
            label.lateness_m + label.distance_m,
        )
    return _Label(label.distance_m + edge.distance_m, label.transfers, label.lateness_m)


def _unwind(came_from: dict[int, tuple[int, PathStep] | None], goal: int, label: _Label) -> Path:
    steps: list[PathStep] = []
    node = goal
    while (link := came_from[node]) is not None:
        parent, step = link
        steps.append(step)
        node = parent
    return Path(node, tuple(reversed(steps)), label.distance_m, label.transfers)
