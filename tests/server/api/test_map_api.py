"""GET /api/v1/map, /map/stations, /map/lanes and /routes/preview."""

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


async def test_route_preview_gives_legs_of_colour_with_distances_and_etas(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, towing_speed_mps=0.5) as kit:
        r = await kit.http.get(
            "/api/v1/routes/preview", params={"from": "Lobby", "to": "Ward A"}, headers=kit.auth()
        )
        assert r.status_code == 200
        preview = r.json()
        assert (preview["from"], preview["to"], preview["mode"]) == ("Lobby", "Ward A", "towing")
        assert [(leg["color"], leg["distance_m"]) for leg in preview["legs"]] == [
            ("blue", 8.0),
            ("green", 5.5),
        ]
        assert [leg["eta_s"] for leg in preview["legs"]] == [16.0, 11.0]
        assert preview["distance_m"] == 13.5 and preview["transfers"] == 1
        # ETA = D / v + transfers * 2 s for stepping across to the next tape
        assert preview["eta_s"] == 13.5 / 0.5 + 2.0
        assert preview["legs"][0]["turns"] == [{"s_m": 9.0, "turn": "left"}]
        unknown = await kit.http.get(
            "/api/v1/routes/preview", params={"from": "Lobby", "to": "Mars"}, headers=kit.auth()
        )
        assert unknown.status_code == 422
        assert unknown.json()["detail"][0]["loc"] == ["query", "to"]
        assert unknown.json()["detail"][0]["msg"].startswith("unknown station 'Mars'")
        unreachable = await kit.http.get(
            "/api/v1/routes/preview", params={"from": "Island", "to": "Lobby"}, headers=kit.auth()
        )
        assert unreachable.status_code == 422
        assert unreachable.json()["detail"][0]["msg"] == (
            "no lane connects station 'Island' to 'Lobby'"
        )
