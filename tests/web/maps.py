"""Inline maps for the dashboard tests, shaped like maps/test_courses.yaml."""

from __future__ import annotations

import math
from typing import Any


def small_map_document() -> dict[str, Any]:
    """A 12 x 8 m floor: a blue lane with a rounded corner, a straight red lane,
    four stations and two areas, walled in."""
    return {
        "format_version": 1,
        "name": "web-test-floor",
        "floor": {"size_m": [12.0, 8.0], "tile_size_m": 0.6},
        "walls": [{"points": [[0, 0], [12, 0], [12, 8], [0, 8], [0, 0]], "thickness_m": 0.15}],
        "areas": [
            {
                "name": "Ward A",
                "kind": "ward",
                "polygon": [[0.5, 0.5], [5, 0.5], [5, 7.5], [0.5, 7.5]],
            },
            {
                "name": "Radiology",
                "kind": "radiology",
                "polygon": [[7, 0.5], [11.5, 0.5], [11.5, 7.5], [7, 7.5]],
            },
        ],
        "lanes": [
            {
                "id": "blue-main",
                "color": "blue",
                "rgb": [30, 90, 220],
                "path": [[1, 2], {"x": 10, "y": 2, "arc_radius_m": 1.0}, [10, 7]],
            },
            {"id": "red-1", "color": "red", "rgb": [215, 40, 40], "path": [[1, 5], [11, 5]]},
        ],
        "stations": [
            {
                "name": "Depot",
                "kind": "depot",
                "lane": "blue-main",
                "pose": {"x": 1.5, "y": 2, "yaw_rad": 0},
            },
            {
                "name": "Ward A bed 1",
                "kind": "pickup",
                "lane": "blue-main",
                "pose": {"x": 4, "y": 2, "yaw_rad": 0},
            },
            {
                "name": "Radiology",
                "kind": "destination",
                "lane": "blue-main",
                "pose": {"x": 10, "y": 6, "yaw_rad": math.pi / 2},
            },
            {
                "name": "Lab",
                "kind": "destination",
                "lane": "red-1",
                "pose": {"x": 9, "y": 5, "yaw_rad": 0},
            },
        ],
        "fiducials": [{"id": 3, "x": 6.0, "y": 3.0}],
    }
