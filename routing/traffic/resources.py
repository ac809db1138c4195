"""The lane graph cut into traffic resources: segments of tape, junction zones, station slots.

A robot towing a chair is about 0.7 m wide; tapes laid side by side (a bundle of
colours 0.1 m apart) are one stretch of corridor to it. So the floor is cut, not
each tape alone:

1. Cut points: every node of the lane graph (stations, transfers, lane ends,
   turn-arounds), each slot's two ends (``SLOT_HALF_M`` either side of a
   station's docking pose along its tape) and each junction zone's two ends,
   projected onto every tape within ``BUNDLE_M``, so the cuts line up across a
   bundle.
2. Pieces: each tape between consecutive cuts.
3. Resources: pieces side by side (a piece's midpoint within ``BUNDLE_M`` of
   another tape, inside that tape's piece) are one resource; a piece within a
   station's slot belongs to that station's ``slot``; within a junction zone to
   that ``junction``. A segment where the corridor branches (three or more
   neighbouring resources) is a ``junction`` too.
4. Corridors: chains of segments and slots between junctions. Each has a
   direction frame; ``Piece.sign`` says whether travel along its tape (+1 along
   the polyline) is the corridor's + direction, so a robot on the red tape and
   one on the blue tape of one bundle compare their directions.

Slots and junctions are exclusive (one robot); a segment may hold robots going
one way (followers), never two ways (``routing.traffic.allocation``).
"""

from __future__ import annotations

import bisect
import itertools
import math
import threading
from collections import defaultdict
from dataclasses import dataclass
from typing import Literal

import numpy as np

from protocol.hospital_map import HospitalMap
from routing.graph import LaneGeometry, LaneGraph
from routing.planner import planner_for

BUNDLE_M = 0.35  # [m] tapes closer than this centre to centre are one corridor for a robot
SLOT_HALF_M = 0.8  # [m] a slot spans this far either side of a docking pose (robot + chair)
JUNCTION_HALF_M = 0.6  # [m] a junction zone spans this far along each tape from the crossing
MIN_PIECE_M = 0.05  # [m] cuts closer than this on one tape are one cut
DRAW_STEP_M = 0.25  # [m] spacing of the points kept for drawing a resource

ResourceKind = Literal["segment", "junction", "slot"]
EXCLUSIVE_KINDS: frozenset[str] = frozenset({"junction", "slot"})


@dataclass(frozen=True, slots=True)
class Piece:
    """Tape ``lane_id`` from ``s_start_m`` to ``s_end_m``, part of ``resource``."""

    lane_id: str
    s_start_m: float
    s_end_m: float
    resource: str
    sign: int  # +1: driving along the tape's polyline is the corridor's + direction


@dataclass(frozen=True)
class Resource:
    id: str
    kind: ResourceKind
    corridor: str
    stations: tuple[str, ...]
    pieces: tuple[Piece, ...]
    outline: tuple[tuple[float, float], ...]  # the longest piece's centre points, for drawing

    @property
    def exclusive(self) -> bool:
        return self.kind in EXCLUSIVE_KINDS


@dataclass(frozen=True, slots=True)
class Step:
    """Part of an edge inside one resource: from ``enter_m`` to ``exit_m`` along the edge,
    which is tape ``lane_id`` from arc length ``s_from_m`` to ``s_to_m`` (driving order)."""

    resource: str
    direction: int  # +1 / -1 in the resource's corridor frame
    enter_m: float
    exit_m: float
    lane_id: str = ""
    s_from_m: float = 0.0
    s_to_m: float = 0.0


class _Parity:
    """Union-find whose members carry a sign relative to their root."""

    def __init__(self, n: int) -> None:
        self.parent = list(range(n))
        self.sign = [1] * n

    def find(self, i: int) -> tuple[int, int]:
        sign = 1
        while self.parent[i] != i:
            sign *= self.sign[i]
            i = self.parent[i]
        return i, sign

    def union(self, a: int, b: int, relative: int) -> None:
        """Join so that sign(b) = relative * sign(a); a contradiction keeps the first."""
        (ra, sa), (rb, sb) = self.find(a), self.find(b)
        if ra != rb:
            self.parent[rb] = ra
            self.sign[rb] = sa * relative * sb


class ResourceMap:
    """Build once per map (``resources_for``); read-only afterwards."""

    def __init__(self, hospital: HospitalMap, graph: LaneGraph) -> None:
        self.hospital = hospital
        self.geometry = graph.geometry
        slots = {name: self.geometry[lane].xy(s) for name, (lane, s) in graph.station_at.items()}
        junctions = [
            self.geometry[lane].xy(s) for lane, g in self.geometry.items() for s in g.junctions
        ]
        cuts = self._cut_points(graph, slots, junctions)
        raw = self._raw_pieces(cuts)
        labels = [self._label(p, slots, junctions) for p in raw]
        uf = _Parity(len(raw))
        self._join_bundles(raw, uf)
        self._join_labels(raw, labels, uf)
        self._build(raw, labels, uf)

    # -- construction -------------------------------------------------------------------

    def _cut_points(
        self,
        graph: LaneGraph,
        slots: dict[str, tuple[float, float]],
        junctions: list[tuple[float, float]],
    ) -> dict[str, list[float]]:
        points = [(n.x_m, n.y_m) for n in graph.nodes]
        for lane, s in graph.station_at.values():
            geo = self.geometry[lane]
            points += [
                geo.xy(max(0.0, s - SLOT_HALF_M)),
                geo.xy(min(geo.length_m, s + SLOT_HALF_M)),
            ]
        for x, y in junctions:
            for geo in self.geometry.values():
                gap, s, _ = geo.project(np.array([x, y]))
                if abs(gap) <= BUNDLE_M:
                    points += [geo.xy(max(0.0, s - JUNCTION_HALF_M))]
                    points += [geo.xy(min(geo.length_m, s + JUNCTION_HALF_M))]
        cuts: dict[str, list[float]] = {}
        for lane_id, geo in self.geometry.items():
            at = [0.0, geo.length_m]
            for x, y in points:
                xy = np.array([x, y])
                if geo.near(xy, BUNDLE_M):
                    gap, s, _ = geo.project(xy)
                    if abs(gap) <= BUNDLE_M:
                        at.append(s)
            merged: list[float] = []
            for s in sorted(at):
                if not merged or s - merged[-1] > MIN_PIECE_M:
                    merged.append(s)
            merged[-1] = geo.length_m
            cuts[lane_id] = merged
        return cuts

    def _raw_pieces(self, cuts: dict[str, list[float]]) -> list[tuple[str, float, float]]:
        return [(lane_id, a, b) for lane_id, at in cuts.items() for a, b in itertools.pairwise(at)]

    def _label(
        self,
        piece: tuple[str, float, float],
        slots: dict[str, tuple[float, float]],
        junctions: list[tuple[float, float]],
    ) -> str | None:
        lane_id, a, b = piece
        mid = self.geometry[lane_id].xy((a + b) / 2)
        for name, xy in sorted(slots.items()):
            if math.dist(mid, xy) < SLOT_HALF_M:
                return f"slot:{name}"
        for k, xy in enumerate(junctions):
            if math.dist(mid, xy) < JUNCTION_HALF_M:
                return f"junction:{k}"
        return None

    def _join_bundles(self, raw: list[tuple[str, float, float]], uf: _Parity) -> None:
        """Pieces side by side on different tapes become one resource."""
        by_lane: dict[str, list[int]] = defaultdict(list)
        for i, (lane_id, _, _) in enumerate(raw):
            by_lane[lane_id].append(i)
        starts = {lid: [raw[i][1] for i in ids] for lid, ids in by_lane.items()}
        for i, (lane_id, a, b) in enumerate(raw):
            geo = self.geometry[lane_id]
            s_mid = (a + b) / 2
            mid = np.array(geo.xy(s_mid))
            heading = _heading(geo, s_mid)
            for other, other_geo in self.geometry.items():
                if other == lane_id or not other_geo.near(mid, BUNDLE_M):
                    continue
                gap, s, other_heading = other_geo.project(mid)
                if abs(gap) > BUNDLE_M:
                    continue
                k = max(0, bisect.bisect_right(starts[other], s) - 1)
                j = by_lane[other][k]
                relative = 1 if math.cos(heading - other_heading) >= 0 else -1
                uf.union(i, j, relative)

    def _join_labels(
        self, raw: list[tuple[str, float, float]], labels: list[str | None], uf: _Parity
    ) -> None:
        first: dict[str, tuple[int, float]] = {}
        for i, label in enumerate(labels):
            if label is None:
                continue
            lane_id, a, b = raw[i]
            heading = _heading(self.geometry[lane_id], (a + b) / 2)
            if label not in first:
                first[label] = (i, heading)
                continue
            j, ref = first[label]
            uf.union(j, i, 1 if math.cos(heading - ref) >= 0 else -1)

    def _build(
        self, raw: list[tuple[str, float, float]], labels: list[str | None], uf: _Parity
    ) -> None:
        groups: dict[int, list[int]] = defaultdict(list)
        for i in range(len(raw)):
            groups[uf.find(i)[0]].append(i)
        names: dict[int, str] = {}
        kinds: dict[int, ResourceKind] = {}
        count = 0
        for root, members in sorted(groups.items(), key=lambda kv: raw[min(kv[1])][:2]):
            tags = sorted({lab for i in members if (lab := labels[i]) is not None})
            slot_tags = [t for t in tags if t.startswith("slot:")]
            if slot_tags:
                names[root] = "slot:" + "+".join(t.removeprefix("slot:") for t in slot_tags)
                kinds[root] = "slot"
            elif tags:
                names[root], kinds[root] = tags[0], "junction"
            else:
                names[root], kinds[root] = f"segment:{count}", "segment"
                count += 1
        neighbours, relation = self._adjacency(raw, uf, names)
        for root, name in names.items():
            if kinds[root] == "segment" and len(neighbours[name]) >= 3:
                kinds[root] = "junction"  # the corridor branches here
        corridor, frame = self._corridors(names, kinds, neighbours, relation)
        self.pieces: dict[str, list[Piece]] = defaultdict(list)
        members_of: dict[str, list[Piece]] = defaultdict(list)
        for i, (lane_id, a, b) in enumerate(raw):
            root, sign = uf.find(i)
            name = names[root]
            piece = Piece(lane_id, a, b, name, sign * frame[name])
            self.pieces[lane_id].append(piece)
            members_of[name].append(piece)
        self._starts = {lid: [p.s_start_m for p in ps] for lid, ps in self.pieces.items()}
        self.resources: dict[str, Resource] = {}
        for root, name in names.items():
            pieces = tuple(members_of[name])
            stations = tuple(name.removeprefix("slot:").split("+")) if kinds[root] == "slot" else ()
            self.resources[name] = Resource(
                name, kinds[root], corridor[name], stations, pieces, self._outline(pieces)
            )
        self.neighbours = {k: frozenset(v) for k, v in neighbours.items()}

    def _adjacency(
        self, raw: list[tuple[str, float, float]], uf: _Parity, names: dict[int, str]
    ) -> tuple[dict[str, set[str]], dict[tuple[str, str], int]]:
        """Resources meeting end to end along a tape, and how their frames relate."""
        neighbours: dict[str, set[str]] = {name: set() for name in names.values()}
        relation: dict[tuple[str, str], int] = {}
        previous: tuple[str, int] | None = None
        last_lane = None
        for i, (lane_id, _, _) in enumerate(raw):
            root, sign = uf.find(i)
            here = (names[root], sign)
            if previous is not None and last_lane == lane_id and previous[0] != here[0]:
                neighbours[previous[0]].add(here[0])
                neighbours[here[0]].add(previous[0])
                relation.setdefault((previous[0], here[0]), previous[1] * here[1])
                relation.setdefault((here[0], previous[0]), previous[1] * here[1])
            previous, last_lane = here, lane_id
        return neighbours, relation

    def _corridors(
        self,
        names: dict[int, str],
        kinds: dict[int, ResourceKind],
        neighbours: dict[str, set[str]],
        relation: dict[tuple[str, str], int],
    ) -> tuple[dict[str, str], dict[str, int]]:
        """Chains of segments and slots between junctions, each with one direction frame."""
        kind_of = {names[r]: kinds[r] for r in names}
        corridor: dict[str, str] = {}
        frame: dict[str, int] = {}
        for start in sorted(kind_of):
            if start in corridor:
                continue
            corridor[start], frame[start] = start, 1
            if kind_of[start] == "junction":
                continue
            todo = [start]
            while todo:
                r = todo.pop()
                for n in sorted(neighbours[r]):
                    if n in corridor or kind_of[n] == "junction":
                        continue
                    corridor[n], frame[n] = start, frame[r] * relation[(r, n)]
                    todo.append(n)
        return corridor, frame

    def _outline(self, pieces: tuple[Piece, ...]) -> tuple[tuple[float, float], ...]:
        longest = max(pieces, key=lambda p: p.s_end_m - p.s_start_m)
        geo = self.geometry[longest.lane_id]
        n = max(2, math.ceil((longest.s_end_m - longest.s_start_m) / DRAW_STEP_M) + 1)
        return tuple(
            (round(x, 3), round(y, 3))
            for x, y in (geo.xy(s) for s in np.linspace(longest.s_start_m, longest.s_end_m, n))
        )

    # -- queries ------------------------------------------------------------------------

    def piece_at(self, lane_id: str, s_m: float) -> Piece:
        pieces = self.pieces[lane_id]
        k = max(0, min(len(pieces) - 1, bisect.bisect_right(self._starts[lane_id], s_m) - 1))
        return pieces[k]

    def at(self, lane_id: str, s_m: float) -> str:
        """The resource of tape ``lane_id`` at arc length ``s_m``."""
        return self.piece_at(lane_id, s_m).resource

    def at_xy(self, x_m: float, y_m: float, *, within_m: float = BUNDLE_M) -> str | None:
        """The resource under a floor position (the nearest tape within ``within_m``)."""
        xy = np.array([x_m, y_m])
        best: tuple[float, str] | None = None
        for lane_id, geo in self.geometry.items():
            if not geo.near(xy, within_m):
                continue
            gap, s, _ = geo.project(xy)
            if abs(gap) <= within_m and (best is None or abs(gap) < best[0]):
                best = (abs(gap), self.at(lane_id, s))
        return None if best is None else best[1]

    def steps(self, lane_id: str, start_s_m: float, end_s_m: float, direction: int) -> list[Step]:
        """The resources driven through from ``start_s_m`` to ``end_s_m`` on one tape, in order.

        ``enter_m`` / ``exit_m`` are distances from the start; consecutive pieces of one
        resource are one step.
        """
        lo, hi = min(start_s_m, end_s_m), max(start_s_m, end_s_m)
        pieces = [p for p in self.pieces[lane_id] if p.s_end_m > lo and p.s_start_m < hi]
        if not pieces:
            pieces = [self.piece_at(lane_id, lo)]
        if direction < 0:
            pieces.reverse()
        out: list[Step] = []
        for p in pieces:
            near, far = (p.s_start_m, p.s_end_m) if direction > 0 else (p.s_end_m, p.s_start_m)
            enter = max(0.0, (near - start_s_m) * direction)
            exit_ = min(hi - lo, (far - start_s_m) * direction)
            s_from, s_to = start_s_m + enter * direction, start_s_m + exit_ * direction
            if out and out[-1].resource == p.resource:
                last = out[-1]
                out[-1] = Step(
                    p.resource, last.direction, last.enter_m, exit_, lane_id, last.s_from_m, s_to
                )
            else:
                out.append(
                    Step(p.resource, direction * p.sign, enter, exit_, lane_id, s_from, s_to)
                )
        return out

    def ahead_on(self, step: Step, x_m: float, y_m: float, *, beside_m: float) -> bool:
        """Whether floor point (x, y) lies on ``step``'s stretch of tape (or one beside it in
        its bundle), more than ``beside_m`` past where the step starts."""
        geo = self.geometry.get(step.lane_id)
        if geo is None:
            return False
        gap, s, _ = geo.project(np.array([x_m, y_m]))
        if abs(gap) > BUNDLE_M:
            return False
        travel = 1.0 if step.s_to_m >= step.s_from_m else -1.0
        along = (s - step.s_from_m) * travel
        return beside_m < along <= abs(step.s_to_m - step.s_from_m) + beside_m

    def along_step(self, step: Step, x_m: float, y_m: float, *, within_m: float) -> float | None:
        """Where floor point (x, y) lies along ``step``'s edge (metres from the edge's start,
        as ``enter_m`` and ``exit_m``), if it is within ``within_m`` of the step's stretch of
        tape; None otherwise."""
        geo = self.geometry.get(step.lane_id)
        if geo is None:
            return None
        xy = np.array([x_m, y_m])
        if not geo.near(xy, within_m):
            return None
        gap, s, _ = geo.project(xy)
        if abs(gap) > within_m:
            return None
        travel = 1.0 if step.s_to_m >= step.s_from_m else -1.0
        along = (s - step.s_from_m) * travel
        if not 0.0 <= along <= abs(step.s_to_m - step.s_from_m):
            return None
        return step.enter_m + along

    def corridor_members(self, corridor: str) -> list[str]:
        return [r.id for r in self.resources.values() if r.corridor == corridor]


def _heading(geo: LaneGeometry, s_m: float) -> float:
    a, b = geo.xy(max(0.0, s_m - 0.05)), geo.xy(min(geo.length_m, s_m + 0.05))
    return math.atan2(b[1] - a[1], b[0] - a[0])


_cache: dict[int, tuple[HospitalMap, ResourceMap]] = {}
_cache_lock = threading.Lock()


def resources_for(hospital: HospitalMap) -> ResourceMap:
    """The map's resources, built once per map object (holding the map keeps ids unique)."""
    with _cache_lock:
        hit = _cache.get(id(hospital))
        if hit is not None and hit[0] is hospital:
            return hit[1]
    built = ResourceMap(hospital, planner_for(hospital).graph)
    with _cache_lock:
        _cache[id(hospital)] = (hospital, built)
        while len(_cache) > 8:
            _cache.pop(next(iter(_cache)))
    return built
