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
from web.parts import polyline_segments
from web.status import RGB, stable_rgb

ARROW_SPACING_M = 1.5  # [m] direction chevrons along a drawn route leg
# Overlays are drawn in screen pixels: a 5 cm tape is a hairline in the floor's
# overview, and a route band must stay readable from there.
ROUTE_WIDTH_PX = 5.0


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


def add_route_nodes(
    scene: viser.SceneApi,
    base: str,
    legs: Sequence[RouteLeg],
    hmap: HospitalMap | None,
    *,
    z_m: float,
    width_px: float = ROUTE_WIDTH_PX,
) -> list[Any]:
    """Draw route legs under ``base``: a band ``width_px`` wide in each lane's colour,
    raised ``z_m`` above the floor so it reads apart from the tape, with darker
    direction arrows.
    Returns the created nodes (the caller removes them when the route changes)."""
    nodes: list[Any] = []
    for i, leg in enumerate(legs):
        drawn = resolve_leg(hmap, leg)
        if drawn is None:
            continue
        seg = polyline_segments(drawn.points, z_m)
        nodes.append(
            scene.add_line_segments(
                f"{base}/leg_{i}", seg, drawn.rgb, thickness=width_px, thickness_units="screen"
            )
        )
        marks = arrow_marks(drawn.points)
        if len(marks):
            z = np.full((len(marks), 2, 1), z_m + 0.02)
            r, g, b = drawn.rgb
            dark = (int(r * 0.6), int(g * 0.6), int(b * 0.6))
            arrows = np.concatenate([marks, z], axis=2)
            nodes.append(
                scene.add_arrows(
                    f"{base}/arrows_{i}",
                    arrows,
                    dark,
                    shaft_radius=0.02,
                    head_radius=0.06,
                    head_length=0.1,
                )
            )
    return nodes
