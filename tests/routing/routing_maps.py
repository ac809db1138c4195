"""Small hospital maps built inline for the routing tests."""

from __future__ import annotations

import math
from typing import Any

from protocol.hospital_map import HospitalMap, parse_map

Point = tuple[float, float] | tuple[float, float, float]  # (x, y) or (x, y, arc_radius_m)


def lane(lane_id: str, color: str, points: list[Point]) -> dict[str, Any]:
    path: list[Any] = [
        list(p) if len(p) == 2 else {"x": p[0], "y": p[1], "arc_radius_m": p[2]} for p in points
    ]
    return {"id": lane_id, "color": color, "rgb": [200, 40, 40], "path": path}


def station(name: str, kind: str, lane_id: str, x: float, y: float, yaw: float = 0.0) -> dict:
    return {"name": name, "kind": kind, "lane": lane_id, "pose": {"x": x, "y": y, "yaw_rad": yaw}}


def build(
    lanes: list[dict],
    stations: list[dict],
    size: tuple[float, float] = (20, 10),
    turnarounds: list[dict] | None = None,
) -> HospitalMap:
    return parse_map(
        {
            "format_version": 1,
            "name": "routing test",
            "floor": {"size_m": list(size)},
            "lanes": lanes,
            "stations": stations,
            "turnarounds": turnarounds or [],
        },
        "routing-test",
    )


def parallel_bundle() -> HospitalMap:
    """Red runs east along y=2; blue joins it 0.10 m to the side at x=5, then turns north.

    A (red, x=2) reaches B (blue, north arm) only by stepping across to blue.
    C sits on red inside the bundle, so the step can happen right at C.
    """
    return build(
        [
            lane("red", "red", [(1, 2), (15, 2)]),
            lane("blue", "blue", [(5, 2.1), (15, 2.1), (15, 8)]),
        ],
        [
            station("A", "pickup", "red", 2, 2),
            station("B", "destination", "blue", 15, 7, math.pi / 2),
            station("C", "pickup", "red", 10, 2),
        ],
    )


def detour_or_shortcut() -> HospitalMap:
    """Green is a U from S (1, 2) round to G (19, 2), 32 m; red cuts across at y=3, 20 m.

    Red's ends touch green's two arms (T junctions), so the shortcut costs two transfers.
    """
    return build(
        [
            lane("green", "green", [(1, 1), (1, 9), (19, 9), (19, 1)]),
            lane("red", "red", [(1, 3), (19, 3)]),
        ],
        [
            station("S", "pickup", "green", 1, 2, math.pi / 2),
            station("G", "destination", "green", 19, 2, -math.pi / 2),
        ],
    )


def islands() -> HospitalMap:
    """Two lanes 2 m apart that never meet, plus a charger on each."""
    return build(
        [
            lane("north", "yellow", [(1, 6), (19, 6)]),
            lane("south", "purple", [(1, 2), (19, 2)]),
        ],
        [
            station("N", "pickup", "north", 3, 6),
            station("S", "destination", "south", 3, 2),
            station("Charger North", "charger", "north", 18, 6),
            station("Charger South", "charger", "south", 18, 2),
        ],
    )


def rounded_corner(radius_m: float) -> HospitalMap:
    """One lane (1,1) -> (11,1) -> (11,7) with its corner rounded; stations at both ends."""
    return build(
        [lane("teal", "teal", [(1, 1), (11, 1, radius_m), (11, 7)])],
        [
            station("Start", "pickup", "teal", 1, 1),
            station("End", "destination", "teal", 11, 7, math.pi / 2),
        ],
    )


def radiology_loop(*, east_link: bool = True, turnaround_x: float | None = None) -> HospitalMap:
    """Blue runs east along y=6; red along y=2 from x=3 to 17, its ends linked to blue by
    green stubs at x=3 (always) and x=17 (``east_link``). Red is drawn west to east.

    ward-1 (blue, x=2) and ward-2 (red, x=12) face east; radiology-2 (red, x=10) faces
    west, radiology-1 (red, x=13) east, lab-1 (blue, x=15) west. ``turnaround_x`` marks a
    turn-around area on red there.
    """
    lanes = [
        lane("blue-main", "blue", [(1, 6), (19, 6)]),
        lane("green-west", "green", [(3, 6), (3, 2)]),
        lane("red-radiology", "red", [(3, 2), (17, 2)]),
    ]
    if east_link:
        lanes.append(lane("green-east", "green", [(17, 6), (17, 2)]))
    return build(
        lanes,
        [
            station("ward-1", "pickup", "blue-main", 2, 6, 0.0),
            station("ward-2", "pickup", "red-radiology", 12, 2, 0.0),
            station("radiology-2", "destination", "red-radiology", 10, 2, math.pi),
            station("radiology-1", "destination", "red-radiology", 13, 2, 0.0),
            station("lab-1", "destination", "blue-main", 15, 6, math.pi),
        ],
        turnarounds=[] if turnaround_x is None else [{"x": turnaround_x, "y": 2, "radius_m": 1.2}],
    )


def crossing() -> HospitalMap:
    """Red runs east along y=5, green crosses it northward at x=10. P (red, x=5) faces east,
    D (red, x=3) faces west: the only way round would be two quarter pivots at the crossing."""
    return build(
        [lane("red", "red", [(1, 5), (19, 5)]), lane("green", "green", [(10, 1), (10, 9)])],
        [
            station("P", "pickup", "red", 5, 5, 0.0),
            station("D", "destination", "red", 3, 5, math.pi),
        ],
    )


def branch_and_ward(
    *,
    ward_yaw: float = -math.pi / 2,
    xray_yaw: float = math.pi / 2,
    turnarounds: list | None = None,
) -> HospitalMap:
    """Yellow runs east along y=3 from the lobby; blue runs beside it, 0.10 m north, and
    turns north through a 1.5 m arc at x=8 into the lab; green (x=14) and red (x=17) are
    spurs from beside yellow north into a ward and x-ray.

    lobby-1 (yellow, x=2) faces east, lab-1 (blue, y=8) north; ward-1 (green, y=8) faces
    ``ward_yaw`` (default south, out of the ward), xray-1 (red, y=8) ``xray_yaw``. A chair
    towed out of the ward onto yellow heading west passes the lab's arc the wrong way.
    """
    return build(
        [
            lane("yellow-main", "yellow", [(1, 3), (19, 3)]),
            lane("blue-lab", "blue", [(1, 3.1), (8, 3.1, 1.5), (8, 9)]),
            lane("green-ward", "green", [(14, 3.1), (14, 9)]),
            lane("red-xray", "red", [(17, 3.1), (17, 9)]),
        ],
        [
            station("lobby-1", "pickup", "yellow-main", 2, 3, 0.0),
            station("ward-1", "pickup", "green-ward", 14, 8, ward_yaw),
            station("lab-1", "destination", "blue-lab", 8, 8, math.pi / 2),
            station("xray-1", "destination", "red-xray", 17, 8, xray_yaw),
        ],
        turnarounds=turnarounds,
    )
