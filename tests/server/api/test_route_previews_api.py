"""GET /api/v1/routes/preview."""

from __future__ import annotations

from server_kit import DatabaseTarget, running

from protocol.hospital_map import HospitalMap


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
