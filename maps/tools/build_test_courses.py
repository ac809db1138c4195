"""Small test courses on one open floor, each far enough from the others (>= 3 m)
that the front camera never sees two courses at once.

Every course has its own tape(s), a start station 1 m after its lane's first point
and an end station 1 m before its last point, and an entry under ``courses:``.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from maps.generate.palette import TAPE_COLOURS
from protocol.geometry import FloatArray

from .mapgen import SPACING_M, TAPE_RGB, MapBuilder, V, offset_path

FLOOR_M = (32.0, 25.0)
EDGE_MARGIN_M = 1.0  # [m] start station after the lane's first point, end before its last
AREA_MARGIN_M = 1.0  # [m] a course's area is its bounding box grown by this


def point_at_arc_length(line: FloatArray, s_m: float) -> tuple[float, float]:
    """The point of a sampled centreline at arc length ``s_m`` (linear between samples)."""
    s = np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(line, axis=0).T))])
    return float(np.interp(s_m, s, line[:, 0])), float(np.interp(s_m, s, line[:, 1]))


def add_course(
    b: MapBuilder,
    name: str,
    lanes: dict[str, tuple[str, list[V]]],
    follow: str,
    description: str,
) -> None:
    """Add a course's lanes, its start and end stations on ``follow`` and its entry."""
    for lane_id, (color, path) in lanes.items():
        # the builders' own saturated colours, else those hospitals use (orange, teal)
        b.lane(lane_id, color, path, rgb=TAPE_RGB.get(color) or TAPE_COLOURS[color])
    xs = [v.x for _, path in lanes.values() for v in path]
    ys = [v.y for _, path in lanes.values() for v in path]
    m = AREA_MARGIN_M
    b.area(name, "other", min(xs) - m, min(ys) - m, max(xs) + m, max(ys) + m)
    lane = b.lanes[follow]
    start = point_at_arc_length(lane.centreline, EDGE_MARGIN_M)
    end = point_at_arc_length(lane.centreline, lane.length_m - EDGE_MARGIN_M)
    b.station(f"{name}-start", "pickup", follow, start, area=name)
    b.station(f"{name}-end", "destination", follow, end, area=name)
    b.course(name, follow, f"{name}-start", f"{name}-end", description)


def add_courses(b: MapBuilder) -> None:
    add_course(
        b,
        "straight",
        {"straight-red": ("red", [V(2.0, 3.0), V(12.0, 3.0)])},
        "straight-red",
        "8 m of straight red tape",
    )
    jog = [V(18.0, 3.0), V(21.5, 3.0, 2.0), V(23.5, 3.5, 2.0), V(28.0, 3.5)]
    add_course(
        b,
        "parallel",
        {
            f"parallel-{color}": (color, offset_path(jog, k * SPACING_M))
            for color, k in (("red", 1), ("yellow", 0), ("blue", -1))
        },
        "parallel-yellow",
        "follow the middle (yellow) of three tapes 0.10 m apart; the bundle jogs 0.5 m left",
    )
    add_course(
        b,
        "s-curve",
        {
            "s-curve-red": (
                "red",
                [V(2.0, 9.0), V(6.0, 9.0, 1.25), V(6.0, 12.0, 1.25), V(10.0, 12.0)],
            )
        },
        "s-curve-red",
        "a left then a right 90 degree arc of radius 1.25 m",
    )
    add_course(
        b,
        "t-junction",
        {
            "t-junction-red": ("red", [V(18.0, 12.95), V(23.0, 12.95), V(23.0, 7.95)]),
            "t-junction-yellow": ("yellow", [V(18.0, 13.05), V(28.0, 13.05)]),
        },
        "t-junction-red",
        "red and yellow run 0.10 m apart; at the T red turns right 90 degrees, yellow goes on",
    )
    add_course(
        b,
        "left-90",
        {"left-90-red": ("red", [V(2.0, 17.0), V(7.0, 17.0), V(7.0, 22.0)])},
        "left-90-red",
        "a sharp taped 90 degree left corner, 4 m before and after",
    )
    add_course(
        b,
        "right-90",
        {"right-90-red": ("red", [V(18.0, 22.0), V(23.0, 22.0), V(23.0, 17.0)])},
        "right-90-red",
        "a sharp taped 90 degree right corner, 4 m before and after",
    )


def build() -> dict[str, Any]:
    b = MapBuilder("TowFleet test courses", size_m=FLOOR_M, seed=11)
    add_courses(b)
    return b.build()
