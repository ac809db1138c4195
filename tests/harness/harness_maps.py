"""A short corridor hospital for the harness tests, written to a YAML file."""

from __future__ import annotations

import math
from pathlib import Path

import yaml

CORRIDOR = {
    "format_version": 1,
    "name": "harness corridor",
    "floor": {"size_m": [24.0, 12.0]},
    "lanes": [{"id": "red", "color": "red", "rgb": [200, 30, 40], "path": [[1, 6], [23, 6]]}],
    "stations": [
        {"name": "depot", "kind": "depot", "lane": "red", "pose": {"x": 3.0, "y": 6.0, "yaw_rad": 0.0}},
        {"name": "ward", "kind": "pickup", "lane": "red",
         "pose": {"x": 10.0, "y": 6.0, "yaw_rad": math.pi}},
        {"name": "xray", "kind": "destination", "lane": "red",
         "pose": {"x": 5.0, "y": 6.0, "yaw_rad": math.pi}},
    ],
    "fiducials": [
        {"id": 1, "x": 9.1, "y": 6.27, "yaw_rad": math.pi},
        {"id": 2, "x": 4.1, "y": 6.27, "yaw_rad": math.pi},
    ],
}  # fmt: skip


def write_corridor(folder: Path) -> Path:
    path = folder / "corridor.yaml"
    path.write_text(yaml.safe_dump(CORRIDOR, sort_keys=False))
    return path
