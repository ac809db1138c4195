"""The lanes of a hospital map as a graph of points along lanes.

Nodes are points on one lane at an arc length s: the lane's two ends, every
station's projection onto its lane, and transfer points. Edges either run along
a lane between neighbouring nodes (both directions, cost = arc length) or are
*transfers*: a step across to another lane where the two run side by side or
meet/cross within ``within_m`` centre-to-centre.

Transfer points are placed where a robot can actually make the step:

- at a junction, the closest approach of the two centrelines;
- along a shared stretch, its two ends, its closest approach and every
  ``transfer_spacing_m`` in between (so a route may switch anywhere along it);
- at every station that has another lane within reach (a station in a bundle
  of parallel tapes can be reached from any of them).

A marked turn-around area (``HospitalMap.turnarounds``) adds a node on every
lane passing within ``TURNAROUND_LANE_TOLERANCE_M`` of its centre; a towing
route may reverse there (``routing.towing_search``).
"""

from __future__ import annotations

import itertools
import math
from dataclasses import dataclass
from functools import cached_property
from typing import Literal

import numpy as np

from protocol.geometry import FloatArray, project_onto_polyline, wrap_angle
from protocol.hospital_map import TURNAROUND_LANE_TOLERANCE_M, HospitalMap, Lane
from routing.contacts import (
    SIDE_BY_SIDE_M,
    Contact,
    arc_lengths,
    find_contacts,
    point_at,
)

TRANSFER_SPACING_M = 2.0  # [m] transfer points along a shared stretch
MERGE_M = 0.005  # [m] points on one lane closer than this become one node
CORNER_MIN_RAD = math.radians(25.0)  # [rad] a vertex turning less than this is "straight"
COARSE_STRIDE = 10  # samples per coarse point (10 cm) for fast projections

EdgeKind = Literal["lane", "transfer"]


@dataclass(frozen=True, slots=True)
class Node:
    lane_id: str
    s_m: float
    x_m: float
    y_m: float


@dataclass(frozen=True, slots=True)
class Edge:
    target: int
    kind: EdgeKind
    distance_m: float


@dataclass(frozen=True)
class LaneGeometry:
    """One lane's sampled centreline with its arc lengths and turn features."""

    lane: Lane
    points: FloatArray
    s_m: FloatArray
    corners: tuple[tuple[float, float], ...]  # (s_m, signed turn rad, + = left)
    junctions: tuple[float, ...]  # s_m where another lane meets or crosses

    @property
    def length_m(self) -> float:
        return float(self.s_m[-1])

    @cached_property
    def _bounds(self) -> tuple[FloatArray, FloatArray]:
        return self.points.min(axis=0), self.points.max(axis=0)

    @cached_property
    def _coarse(self) -> FloatArray:
        """Every 10th sample (10 cm): chords stray < 1 mm from arcs of radius >= 1.25 m."""
        idx = np.unique(
            np.append(np.arange(0, len(self.points), COARSE_STRIDE), len(self.points) - 1)
        )
        return self.points[idx]

    def near(self, xy: FloatArray, margin_m: float) -> bool:
        """Whether ``xy`` lies in the lane's bounding box grown by ``margin_m`` (cheap prefilter)."""
        lo, hi = self._bounds
        return bool(np.all(xy >= lo - margin_m) and np.all(xy <= hi + margin_m))

    def project(self, xy: FloatArray) -> tuple[float, float, float]:
        """``project_onto_polyline`` on the centreline: coarse search, then a 1 cm refinement.

        The coarse pass finds s to within a sample spacing; the exact projection
        then runs on the 1 cm samples within 0.3 m of it only.
        """
        _, s_coarse, _ = project_onto_polyline(self._coarse, xy)
        lo = int(np.searchsorted(self.s_m, s_coarse - 0.3))
        hi = int(np.searchsorted(self.s_m, s_coarse + 0.3)) + 1
        lo, hi = max(0, min(lo, len(self.points) - 2)), min(len(self.points), max(hi, lo + 2))
        gap, s_local, heading = project_onto_polyline(self.points[lo:hi], xy)
        return gap, float(self.s_m[lo]) + s_local, heading

    def xy(self, s_m: float) -> tuple[float, float]:
        p = point_at(self.points, self.s_m, s_m)
        return float(p[0]), float(p[1])


def lane_corners(lane: Lane, points: FloatArray) -> tuple[tuple[float, float], ...]:
    """Vertices of the lane's path turning by at least ``CORNER_MIN_RAD``.

    The turn at vertex i is wrap(h_out - h_in) with h the segment headings; its
    s is the vertex's projection onto the (possibly filleted) centreline.
    """
    verts = np.array([[v.x, v.y] for v in lane.path])
    corners = []
    for i in range(1, len(verts) - 1):
        d_in, d_out = verts[i] - verts[i - 1], verts[i + 1] - verts[i]
        turn = wrap_angle(math.atan2(d_out[1], d_out[0]) - math.atan2(d_in[1], d_in[0]))
        if abs(turn) >= CORNER_MIN_RAD:
            corners.append((project_onto_polyline(points, verts[i])[1], turn))
    return tuple(corners)


class LaneGraph:
    """Build once per map; read-only afterwards (safe to share between requests)."""

    def __init__(
        self,
        hospital: HospitalMap,
        *,
        within_m: float = SIDE_BY_SIDE_M,
        transfer_spacing_m: float = TRANSFER_SPACING_M,
    ) -> None:
        self.within_m = within_m
        self._spacing_m = transfer_spacing_m
        points = {lane.id: lane.centreline for lane in hospital.lanes}
        self._positions: dict[str, list[float]] = {
            lid: [0.0, float(arc_lengths(p)[-1])] for lid, p in points.items()
        }
        self._transfers: list[tuple[str, float, str, float]] = []
        junctions: dict[str, list[float]] = {lid: [] for lid in points}
        self._add_contact_transfers(hospital, points, junctions)
        self.station_at: dict[str, tuple[str, float]] = {}
        self._add_station_transfers(hospital, points)
        turnaround_at = self._add_turnaround_positions(hospital, points)
        self.geometry = {
            lane.id: LaneGeometry(
                lane,
                points[lane.id],
                arc_lengths(points[lane.id]),
                lane_corners(lane, points[lane.id]),
                tuple(sorted(junctions[lane.id])),
            )
            for lane in hospital.lanes
        }
        self.nodes: list[Node] = []
        self.lane_nodes: dict[str, list[int]] = {}
        self.adjacency: list[list[Edge]] = []
        self._build_nodes_and_edges()
        self.station_node = {
            name: self.node_on(lane_id, s) for name, (lane_id, s) in self.station_at.items()
        }
        self.turnaround_node: dict[int, int] = {
            self.node_on(lane_id, s): i for lane_id, s, i in turnaround_at
        }  # node -> index in ``hospital.turnarounds``

    # -- construction -------------------------------------------------------------------

    def _add_transfer(self, lane_a: str, s_a: float, lane_b: str, s_b: float) -> None:
        self._positions[lane_a].append(s_a)
        self._positions[lane_b].append(s_b)
        self._transfers.append((lane_a, s_a, lane_b, s_b))

    def _add_contact_transfers(
        self,
        hospital: HospitalMap,
        points: dict[str, FloatArray],
        junctions: dict[str, list[float]],
    ) -> None:
        lanes = hospital.lanes
        for i, a in enumerate(lanes):
            for b in lanes[i + 1 :]:
                for c in find_contacts(points[a.id], points[b.id], within_m=self.within_m):
                    if c.kind == "junction":
                        self._add_transfer(a.id, c.a_closest_s_m, b.id, c.b_closest_s_m)
                        junctions[a.id].append(c.a_closest_s_m)
                        junctions[b.id].append(c.b_closest_s_m)
                    else:
                        self._add_stretch_transfers(a.id, points[a.id], b.id, points[b.id], c)

    def _add_stretch_transfers(
        self, a_id: str, a_pts: FloatArray, b_id: str, b_pts: FloatArray, c: Contact
    ) -> None:
        inner = np.arange(c.a_start_s_m + self._spacing_m, c.a_end_s_m, self._spacing_m)
        s_a_all = [c.a_start_s_m, c.a_end_s_m, c.a_closest_s_m, *inner.tolist()]
        s_along = arc_lengths(a_pts)
        for s_a in s_a_all:
            gap, s_b, _ = project_onto_polyline(b_pts, point_at(a_pts, s_along, s_a))
            # Probes are 2 cm apart: allow the projection a hair beyond the threshold.
            if abs(gap) <= self.within_m + 0.01:
                self._add_transfer(a_id, s_a, b_id, s_b)

    def _add_station_transfers(self, hospital: HospitalMap, points: dict[str, FloatArray]) -> None:
        for st in hospital.stations:
            xy = np.array([st.pose.x, st.pose.y])
            s_home = project_onto_polyline(points[st.lane], xy)[1]
            self.station_at[st.name] = (st.lane, s_home)
            self._positions[st.lane].append(s_home)
            for other, pts in points.items():
                if other == st.lane:
                    continue
                gap, s_other, _ = project_onto_polyline(pts, xy)
                if abs(gap) <= self.within_m:
                    self._add_transfer(st.lane, s_home, other, s_other)

    def _add_turnaround_positions(
        self, hospital: HospitalMap, points: dict[str, FloatArray]
    ) -> list[tuple[str, float, int]]:
        """(lane, s, index) of every marked turn-around on every lane it sits on."""
        out = []
        for i, area in enumerate(hospital.turnarounds):
            xy = np.array([area.x, area.y])
            for lane_id, pts in points.items():
                gap, s, _ = project_onto_polyline(pts, xy)
                if abs(gap) <= TURNAROUND_LANE_TOLERANCE_M:
                    self._positions[lane_id].append(s)
                    out.append((lane_id, s, i))
        return out

    def _build_nodes_and_edges(self) -> None:
        for lane_id, positions in self._positions.items():
            merged: list[float] = []
            for s in sorted(positions):
                if not merged or s - merged[-1] > MERGE_M:
                    merged.append(s)
            ids = []
            for s in merged:
                x, y = self.geometry[lane_id].xy(s)
                ids.append(len(self.nodes))
                self.nodes.append(Node(lane_id, s, x, y))
                self.adjacency.append([])
            self.lane_nodes[lane_id] = ids
            for u, v in itertools.pairwise(ids):
                d = self.nodes[v].s_m - self.nodes[u].s_m
                self.adjacency[u].append(Edge(v, "lane", d))
                self.adjacency[v].append(Edge(u, "lane", d))
        for lane_a, s_a, lane_b, s_b in self._transfers:
            u, v = self.node_on(lane_a, s_a), self.node_on(lane_b, s_b)
            d = math.hypot(
                self.nodes[u].x_m - self.nodes[v].x_m, self.nodes[u].y_m - self.nodes[v].y_m
            )
            self.adjacency[u].append(Edge(v, "transfer", d))
            self.adjacency[v].append(Edge(u, "transfer", d))

    # -- queries ------------------------------------------------------------------------

    def node_on(self, lane_id: str, s_m: float) -> int:
        """The node of ``lane_id`` nearest to arc length ``s_m``."""
        ids = self.lane_nodes[lane_id]
        s = np.array([self.nodes[i].s_m for i in ids])
        return ids[int(np.argmin(np.abs(s - s_m)))]

    def neighbours_on_lane(self, lane_id: str, s_m: float) -> list[int]:
        """The nodes just before and just after ``s_m`` on the lane (one if s is a node)."""
        ids = self.lane_nodes[lane_id]
        s = np.array([self.nodes[i].s_m for i in ids])
        k = int(np.searchsorted(s, s_m))
        around = [ids[j] for j in (k - 1, k) if 0 <= j < len(ids)]
        return [i for i in around if abs(self.nodes[i].s_m - s_m) <= MERGE_M] or around

    @property
    def transfer_count(self) -> int:
        return len(self._transfers)
