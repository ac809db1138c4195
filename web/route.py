"""Planned route legs as polylines on the map, and the trail's fading colours.

An agent reports its route as legs: a lane colour plus either the polyline or the
two ends (station names or points). The dashboard cuts the drawn piece out of the
map's lane centreline so a leg given by its ends still follows the tape's curves.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser

from protocol.geometry import FloatArray, project_onto_polyline
from protocol.hospital_map import HospitalMap, Lane
from web.models import RouteLeg, finite_points
from web.parts import polyline_segments, simplified
from web.status import RGB, stable_rgb

ARROW_SPACING_M = 5.0  # [m] direction chevrons along a drawn route leg (each is 2 segments)
# Overlays are drawn in screen pixels: a 5 cm tape is a hairline in the floor's
# overview, and a route band must stay readable from there.
ROUTE_WIDTH_PX = 5.0
# A 5 px band hides a 3 cm bend even in the closest view; every point dropped is two
# indices fewer for every browser.
SIMPLIFY_M = 0.03  # [m] centreline points within 3 cm of a straight run are not drawn


@dataclass(frozen=True)
class DrawnLeg:
    points: FloatArray  # (N, 2) metres in G, in travel order
    rgb: RGB


def lane_between(lane: Lane, start_xy: FloatArray, end_xy: FloatArray) -> FloatArray:
    """The piece of a lane's centreline between the feet of two points, in travel
    order from ``start`` to ``end`` (reversed when ``end`` lies upstream)."""
    line = lane.centreline
    _, s0, _ = project_onto_polyline(line, np.asarray(start_xy, dtype=np.float64))
    _, s1, _ = project_onto_polyline(line, np.asarray(end_xy, dtype=np.float64))
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(line, axis=0), axis=1))])
    lo, hi = sorted((s0, s1))
    inner = line[(s > lo) & (s < hi)]
    piece = np.vstack([_point_at(line, s, lo), inner, _point_at(line, s, hi)])
    return piece if s0 <= s1 else piece[::-1]


def _point_at(line: FloatArray, s: FloatArray, at_m: float) -> FloatArray:
    return np.column_stack([np.interp(at_m, s, line[:, 0]), np.interp(at_m, s, line[:, 1])])


def _end_xy(hmap: HospitalMap, end: str | tuple[float, float] | None) -> FloatArray | None:
    if end is None:
        return None
    if isinstance(end, str):
        try:
            st = hmap.station(end)
        except KeyError:
            return None
        return np.array([st.pose.x, st.pose.y])
    return np.array(end, dtype=np.float64)


def _leg_lane(hmap: HospitalMap, leg: RouteLeg, start: FloatArray) -> Lane | None:
    """The leg's lane: by id, else the lane of its colour nearest to the start."""
    if leg.lane is not None:
        try:
            return hmap.lane(leg.lane)
        except KeyError:
            pass
    candidates = hmap.lanes_of_color(leg.color) if leg.color else []
    if not candidates:
        return None
    return min(candidates, key=lambda ln: abs(project_onto_polyline(ln.centreline, start)[0]))


def leg_rgb(hmap: HospitalMap | None, leg: RouteLeg) -> RGB:
    if leg.rgb is not None:
        return leg.rgb
    if hmap is not None:
        if leg.lane is not None:
            try:
                return hmap.lane(leg.lane).rgb
            except KeyError:
                pass
        if leg.color and (lanes := hmap.lanes_of_color(leg.color)):
            return lanes[0].rgb
    return stable_rgb(leg.color or leg.lane or "route")


def resolve_leg(hmap: HospitalMap | None, leg: RouteLeg) -> DrawnLeg | None:
    """The polyline to draw for one leg, or None when it cannot be placed."""
    rgb = leg_rgb(hmap, leg)
    pts = finite_points(leg.points)
    if len(pts) >= 2:
        return DrawnLeg(np.array(pts, dtype=np.float64), rgb)
    if hmap is None:
        return None
    start, end = _end_xy(hmap, leg.start), _end_xy(hmap, leg.end)
    if start is None or end is None:
        return None
    lane = _leg_lane(hmap, leg, start)
    if lane is None:
        return DrawnLeg(np.vstack([start, end]), rgb)
    return DrawnLeg(lane_between(lane, start, end), rgb)


def arrow_marks(points: FloatArray, *, spacing_m: float = ARROW_SPACING_M) -> FloatArray:
    """(M, 2, 2) short arrows (tail, head) every ``spacing_m`` along a polyline, each
    0.25 m long and pointing along the travel direction."""
    pts = np.asarray(points, dtype=np.float64)
    if len(pts) < 2:
        return np.zeros((0, 2, 2))
    s = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(pts, axis=0), axis=1))])
    if s[-1] < 0.3:
        return np.zeros((0, 2, 2))
    at = np.arange(spacing_m / 2, s[-1] - 0.25, spacing_m)
    tails = np.column_stack([np.interp(at, s, pts[:, 0]), np.interp(at, s, pts[:, 1])])
    ahead = at + 0.25
    heads = np.column_stack([np.interp(ahead, s, pts[:, 0]), np.interp(ahead, s, pts[:, 1])])
    return np.stack([tails, heads], axis=1)


def fade_colors(base_rgb: RGB, floor_rgb: RGB, weights: FloatArray) -> FloatArray:
    """(N, 3) uint8-valued colours c = floor + w (base - floor): w = 1 shows the robot's
    colour, w = 0 melts into the floor."""
    base = np.asarray(base_rgb, dtype=np.float64)
    floor = np.asarray(floor_rgb, dtype=np.float64)
    w = np.clip(np.asarray(weights, dtype=np.float64), 0.0, 1.0)[:, None]
    return np.round(floor + w * (base - floor))


def chevrons(marks: FloatArray) -> FloatArray:
    """(M, 2, 2) arrows (tail, head) -> (2M, 2, 2) segments of a chevron ">" each:
    from 0.12 m either side of the tail to the head."""
    marks = np.asarray(marks, dtype=np.float64).reshape(-1, 2, 2)
    tails, heads = marks[:, 0], marks[:, 1]
    d = heads - tails
    d /= np.maximum(np.linalg.norm(d, axis=1, keepdims=True), 1e-9)
    side = np.column_stack([-d[:, 1], d[:, 0]]) * 0.12
    left = np.stack([tails + side, heads], axis=1)
    right = np.stack([tails - side, heads], axis=1)
    return np.stack([left, right], axis=1).reshape(-1, 2, 2)


@dataclass(frozen=True)
class RouteGeometry:
    """Every leg of a route, its band and its direction chevrons, as one batch of
    line segments: a route is one scene node (one draw call) however many legs."""

    segments: np.ndarray  # (N, 2, 3) float32
    rgb: np.ndarray  # (N, 2, 3) uint8: the band in its lane's colour, chevrons darker


def route_geometry(
    legs: Sequence[RouteLeg], hmap: HospitalMap | None, *, z_m: float
) -> RouteGeometry:
    """Route legs as a band ``z_m`` above the floor, so it reads apart from the tape,
    with chevrons in the travel direction 2 cm above it, 0.6 times the lane colour."""
    segs: list[FloatArray] = []
    rgbs: list[np.ndarray] = []
    for leg in legs:
        drawn = resolve_leg(hmap, leg)
        if drawn is None:
            continue
        band = polyline_segments(drawn.points[simplified(drawn.points, SIMPLIFY_M)], z_m)
        marks = chevrons(arrow_marks(drawn.points))
        marks_3d = np.concatenate([marks, np.full((len(marks), 2, 1), z_m + 0.02)], axis=2)
        lane = np.array(drawn.rgb, dtype=np.float64)
        for seg, rgb in ((band, lane), (marks_3d, lane * 0.6)):
            segs.append(seg)
            rgbs.append(np.broadcast_to(rgb.astype(np.uint8), seg.shape))
    if not segs:
        return RouteGeometry(np.zeros((0, 2, 3), np.float32), np.zeros((0, 2, 3), np.uint8))
    return RouteGeometry(np.concatenate(segs).astype(np.float32), np.concatenate(rgbs))


def add_route_nodes(
    scene: viser.SceneApi,
    base: str,
    legs: Sequence[RouteLeg],
    hmap: HospitalMap | None,
    *,
    z_m: float,
    width_px: float = ROUTE_WIDTH_PX,
) -> list[Any]:
    """Draw route legs under ``base`` as one node, ``legs``: a band ``width_px`` wide
    in each lane's colour with chevrons in the travel direction. Returns the created
    nodes (none for nothing to draw; the caller removes them when the route changes)."""
    geo = route_geometry(legs, hmap, z_m=z_m)
    if not len(geo.segments):
        return []
    node = scene.add_line_segments(
        f"{base}/legs", geo.segments, geo.rgb, thickness=width_px, thickness_units="screen"
    )
    return [node]
