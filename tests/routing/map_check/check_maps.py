"""Small hand-made maps for the map check's tests: one good corridor and edits of it."""

from __future__ import annotations

import copy
import math
from collections.abc import Sequence
from typing import Any

from protocol.hospital_map import HospitalMap, parse_map

BLUE = [25, 90, 200]


def corridor() -> dict[str, Any]:
    """A blue tape along y = 2 from x = 1 to 19: a pickup at x = 3 and a destination at
    x = 17, both facing east (rides tow east), a charger at x = 8. Passes every rule."""
    return {
        "format_version": 1,
        "name": "check test corridor",
        "floor": {"size_m": [20.0, 10.0]},
        "lanes": [
            {"id": "blue-main", "color": "blue", "rgb": BLUE, "path": [[1.0, 2.0], [19.0, 2.0]]}
        ],
        "stations": [
            station("lobby", "pickup", "blue-main", 3.0, 2.0),
            station("charger", "charger", "blue-main", 8.0, 2.0),
            station("lab", "destination", "blue-main", 17.0, 2.0),
        ],
    }


def station(
    name: str, kind: str, lane: str, x: float, y: float, yaw: float = 0.0
) -> dict[str, Any]:
    return {"name": name, "kind": kind, "lane": lane, "pose": {"x": x, "y": y, "yaw_rad": yaw}}


def lane(lane_id: str, color: str, rgb: list[int], path: list[Any]) -> dict[str, Any]:
    return {"id": lane_id, "color": color, "rgb": rgb, "path": path}


def with_parts(
    *,
    lanes: Sequence[dict[str, Any]] = (),
    stations: Sequence[dict[str, Any]] = (),
    drop: Sequence[str] = (),
) -> HospitalMap:
    """The corridor plus ``lanes`` and ``stations``, less the stations named in ``drop``."""
    data = copy.deepcopy(corridor())
    data["lanes"] += list(lanes)
    data["stations"] = [s for s in data["stations"] if s["name"] not in drop] + list(stations)
    return parse_map(data, "check-test")


NORTH = math.pi / 2
