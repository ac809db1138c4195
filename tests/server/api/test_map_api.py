"""GET /api/v1/map, /map/stations and /map/lanes."""

from __future__ import annotations

import itertools
import math

from server_kit import DatabaseTarget, running

from protocol.hospital_map import HospitalMap


async def test_map_stations_and_lanes(database: DatabaseTarget, ward: HospitalMap) -> None:
    async with running(database, ward) as kit:
        full = (await kit.http.get("/api/v1/map", headers=kit.auth())).json()
        assert full["name"] == "test-ward" and len(full["lanes"]) == 4
        stations = (await kit.http.get("/api/v1/map/stations", headers=kit.auth())).json()
        lobby = next(s for s in stations if s["name"] == "Lobby")
        assert lobby == {
            "name": "Lobby",
            "kind": "pickup",
            "lane": "blue-main",
            "pose": {"x": 2.0, "y": 2.0, "yaw_rad": 0.0},
            "area": None,
        }
        lanes = (await kit.http.get("/api/v1/map/lanes", headers=kit.auth())).json()
        blue = next(lane for lane in lanes if lane["id"] == "blue-main")
        assert (blue["color"], blue["rgb"], blue["width_m"]) == ("blue", [30, 90, 200], 0.05)
        points = blue["points"]
        assert points[0] == [1.0, 2.0] and points[-1] == [19.0, 2.0]
        steps = [math.dist(a, b) for a, b in itertools.pairwise(points)]
        assert max(steps) <= 0.1 + 1e-6 and len(points) == 181  # 18 m every 0.1 m
