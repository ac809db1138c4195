"""POST /api/v1/rides refuses, when asked, a ride no towing route can deliver facing its stations.

The floor is built here: blue runs east along y = 6, red along y = 2 from x = 3
to 17, linked to blue only by a green stub at x = 3 (red's east end meets no
lane). radiology-2 on red faces west, so a chair could only arrive there from
red's east end; ward-2's chair on red faces east, toward that dead end.
"""

from __future__ import annotations

import math

from server_kit import DatabaseTarget, running

from protocol.hospital_map import HospitalMap, parse_map


def _lane(lane_id: str, color: str, path: list[list[float]]) -> dict[str, object]:
    return {"id": lane_id, "color": color, "rgb": [200, 40, 40], "path": path}


def _station(name: str, kind: str, lane: str, x: float, y: float, yaw: float) -> dict[str, object]:
    return {"name": name, "kind": kind, "lane": lane, "pose": {"x": x, "y": y, "yaw_rad": yaw}}


def dead_end_floor() -> HospitalMap:
    return parse_map(
        {
            "format_version": 1,
            "name": "dead-end radiology",
            "floor": {"size_m": [20.0, 10.0]},
            "lanes": [
                _lane("blue-main", "blue", [[1, 6], [19, 6]]),
                _lane("green-west", "green", [[3, 6], [3, 2]]),
                _lane("red-radiology", "red", [[3, 2], [17, 2]]),
            ],
            "stations": [
                _station("ward-1", "pickup", "blue-main", 2, 6, 0.0),
                _station("ward-2", "pickup", "red-radiology", 12, 2, 0.0),
                _station("radiology-1", "destination", "red-radiology", 13, 2, 0.0),
                _station("radiology-2", "destination", "red-radiology", 10, 2, math.pi),
                _station("depot", "depot", "blue-main", 18, 6, 0.0),
            ],
        },
        "dead-end.yaml",
    )


async def test_a_destination_no_route_reaches_facing_its_way_is_refused_with_the_reason(
    database: DatabaseTarget,
) -> None:
    async with running(database, dead_end_floor()) as kit:
        body = {"pickup": "ward-1", "destination": "radiology-2"}
        r = await kit.http.post("/api/v1/rides", json=body, headers=kit.auth())
        assert r.status_code == 422, r.text
        reason = (
            "radiology-2 faces west along lane 'red-radiology'; no towing route arrives "
            "travelling west (the lane's east end, 7.0 m behind the station, meets no other lane)"
        )
        assert r.json()["message"] == f"destination: {reason}"
        assert r.json()["detail"] == [
            {"loc": ["body", "destination"], "msg": reason, "type": "route_unavailable"}
        ]
        # the station facing east on the same lane is reached, from red's west end
        ok = await kit.http.post(
            "/api/v1/rides",
            json={"pickup": "ward-1", "destination": "radiology-1"},
            headers=kit.auth(),
        )
        assert ok.status_code == 201, ok.text
        page = (await kit.http.get("/api/v1/rides", headers=kit.auth())).json()
        assert [ride["destination"] for ride in page["items"]] == ["radiology-1"]


async def test_a_pickup_whose_chair_faces_away_from_the_only_route_is_refused_naming_the_pickup(
    database: DatabaseTarget,
) -> None:
    async with running(database, dead_end_floor()) as kit:
        body = {"pickup": "ward-2", "destination": "radiology-2"}
        r = await kit.http.post("/api/v1/rides", json=body, headers=kit.auth())
        assert r.status_code == 422, r.text
        assert r.json()["message"] == (
            "pickup: ward-2's chair faces east along lane 'red-radiology'; no towing route "
            "leaves it travelling east (the lane's east end, 5.0 m ahead, meets no other lane)"
        )
        assert r.json()["detail"][0]["loc"] == ["body", "pickup"]
