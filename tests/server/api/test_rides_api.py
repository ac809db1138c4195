"""POST/GET /api/v1/rides: shapes, validation messages, idempotency, pagination, limits."""

from __future__ import annotations

import asyncio
import base64
from typing import Any

from server_kit import DatabaseTarget, running

from protocol.hospital_map import HospitalMap

RIDE_FIELDS = {
    "id",
    "status",
    "pickup",
    "destination",
    "priority",
    "wheelchair_model",
    "patient_ref",
    "robot_id",
    "failure_reason",
    "docking_blocked",
    "created_at",
    "updated_at",
}


async def test_create_answers_201_and_read_returns_the_same_shape_with_history(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward) as kit:
        body = {
            "pickup": "Lobby",
            "destination": "Radiology",
            "priority": "urgent",
            "wheelchair_model": "bariatric-22",
            "patient_ref": "ENC-2024-00017",
        }
        r = await kit.http.post("/api/v1/rides", json=body, headers=kit.auth())
        assert r.status_code == 201
        ride = r.json()
        assert set(ride) == RIDE_FIELDS
        assert ride["status"] == "queued" and ride["priority"] == "urgent"
        assert r.headers["location"] == f"/api/v1/rides/{ride['id']}"
        read = (await kit.http.get(f"/api/v1/rides/{ride['id']}", headers=kit.auth())).json()
        assert {k: read[k] for k in RIDE_FIELDS} == ride
        assert [(e["from_status"], e["to_status"]) for e in read["events"]] == [(None, "queued")]
        assert read["events"][0]["actor"].startswith("token:")


async def test_bad_input_gets_422_naming_the_field_or_the_station(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward) as kit:

        async def post(body: dict[str, object]) -> dict[str, Any]:
            r = await kit.http.post("/api/v1/rides", json=body, headers=kit.auth())
            assert r.status_code == 422, r.text
            return r.json()  # type: ignore[no-any-return]

        missing = await post({"pickup": "Lobby"})
        assert missing["message"] == "destination: Field required"
        assert missing["detail"][0]["loc"] == ["body", "destination"]
        bad_priority = await post({"pickup": "Lobby", "destination": "Ward A", "priority": "asap"})
        assert bad_priority["message"].startswith("priority: Input should be 'normal' or 'urgent'")
        unknown = await post({"pickup": "Ward Z", "destination": "Ward A"})
        assert unknown["message"].startswith("pickup: unknown station 'Ward Z' (known: Cardiology,")
        unreachable = await post({"pickup": "Lobby", "destination": "Island"})
        assert unreachable["message"] == "destination: no lane connects station 'Lobby' to 'Island'"
        same = await post({"pickup": "Lobby", "destination": "Lobby"})
        assert same["message"] == "destination: destination is the same station as pickup"
        chair = await post({"pickup": "Lobby", "destination": "Ward A", "wheelchair_model": "x"})
        assert chair["message"].startswith("wheelchair_model: unknown wheelchair model 'x'")
        # No names or health data: unknown fields are refused, a spaced patient_ref too.
        named = await post({"pickup": "Lobby", "destination": "Ward A", "patient_name": "J. Doe"})
        assert named["message"] == "patient_name: Extra inputs are not permitted"
        spaced = await post({"pickup": "Lobby", "destination": "Ward A", "patient_ref": "John Doe"})
        assert spaced["detail"][0]["loc"] == ["body", "patient_ref"]


async def test_a_retry_with_the_same_idempotency_key_returns_the_same_ride(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward) as kit:
        body = {"pickup": "Lobby", "destination": "Ward A"}
        headers = {**kit.auth(), "Idempotency-Key": "req-7f3a"}
        first = await kit.http.post("/api/v1/rides", json=body, headers=headers)
        again = await kit.http.post("/api/v1/rides", json=body, headers=headers)
        assert first.status_code == again.status_code == 201
        assert again.json() == first.json()
        assert again.headers["idempotent-replayed"] == "true"
        other = await kit.http.post(
            "/api/v1/rides", json={**body, "priority": "urgent"}, headers=headers
        )
        assert other.status_code == 422
        assert other.json()["detail"][0]["loc"] == ["header", "Idempotency-Key"]
        assert "already used for ride" in other.json()["message"]
        page = (await kit.http.get("/api/v1/rides", headers=kit.auth())).json()
        assert [r["id"] for r in page["items"]] == [first.json()["id"]]


async def test_an_idempotency_key_is_its_callers_own(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward) as kit:
        body = {"pickup": "Lobby", "destination": "Ward A", "patient_ref": "ENC-17"}
        key = {"Idempotency-Key": "ward-a-bed-4"}
        staff = await kit.http.post("/api/v1/rides", json=body, headers={**kit.auth(), **key})
        admin = await kit.http.post(
            "/api/v1/rides", json=body, headers={**kit.auth("admin"), **key}
        )
        assert staff.status_code == admin.status_code == 201
        assert admin.json()["id"] != staff.json()["id"]  # a new ride, not the staff's
        assert "idempotent-replayed" not in admin.headers
        retry = await kit.http.post("/api/v1/rides", json=body, headers={**kit.auth(), **key})
        assert (retry.json()["id"], retry.headers["idempotent-replayed"]) == (
            staff.json()["id"],
            "true",
        )
        concurrent = await asyncio.gather(
            *(
                kit.http.post(
                    "/api/v1/rides", json=body, headers={**kit.auth(role), "Idempotency-Key": "k9"}
                )
                for role in ("staff", "admin", "staff", "admin")
            )
        )
        ids = [r.json()["id"] for r in concurrent]
        assert ids[0] == ids[2] and ids[1] == ids[3] and ids[0] != ids[1]
        page = (await kit.http.get("/api/v1/rides", headers=kit.auth())).json()
        assert len(page["items"]) == 4


async def test_listing_filters_and_pages_newest_first(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward) as kit:
        ids = [
            (await kit.request_ride("Lobby", "Ward A", priority=p))["id"]
            for p in ("normal", "urgent", "normal", "urgent", "normal")
        ]
        first = (await kit.http.get("/api/v1/rides?limit=2", headers=kit.auth())).json()
        assert [r["id"] for r in first["items"]] == [ids[4], ids[3]]
        second = (
            await kit.http.get(
                f"/api/v1/rides?limit=2&cursor={first['next_cursor']}", headers=kit.auth()
            )
        ).json()
        third = (
            await kit.http.get(
                f"/api/v1/rides?limit=2&cursor={second['next_cursor']}", headers=kit.auth()
            )
        ).json()
        assert [r["id"] for r in second["items"] + third["items"]] == [ids[2], ids[1], ids[0]]
        assert third["next_cursor"] is None
        urgent = (await kit.http.get("/api/v1/rides?priority=urgent", headers=kit.auth())).json()
        assert [r["id"] for r in urgent["items"]] == [ids[3], ids[1]]
        await kit.http.post(f"/api/v1/rides/{ids[0]}/cancel", headers=kit.auth())
        both = (
            await kit.http.get("/api/v1/rides?status=cancelled&status=failed", headers=kit.auth())
        ).json()
        assert [r["id"] for r in both["items"]] == [ids[0]]
        bad = await kit.http.get("/api/v1/rides?cursor=bm9wZQ", headers=kit.auth())
        assert bad.status_code == 422 and bad.json()["message"].startswith("cursor:")
        missing = await kit.http.get("/api/v1/rides/99999", headers=kit.auth())
        assert missing.status_code == 404 and missing.json()["detail"] == "ride 99999 not found"
        for odd in ("abc", "99999999999", "٣"):
            r = await kit.http.get(f"/api/v1/rides/{odd}", headers=kit.auth())
            assert r.status_code == 404 and r.json()["detail"] == f"ride {odd} not found"
        huge = base64.urlsafe_b64encode(b"ride:99999999999").decode()
        r = await kit.http.get(f"/api/v1/rides?cursor={huge}", headers=kit.auth())
        assert r.status_code == 422


async def test_bodies_over_the_limit_are_refused_with_413(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, max_body_bytes=2048) as kit:
        huge = {"pickup": "Lobby", "destination": "Ward A", "patient_ref": "x" * 5000}
        r = await kit.http.post("/api/v1/rides", json=huge, headers=kit.auth())
        assert r.status_code == 413
        assert r.json()["detail"] == "request body larger than 2048 bytes"


async def test_concurrent_retries_with_one_key_create_one_ride(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward) as kit:
        body = {"pickup": "Depot", "destination": "Radiology"}
        headers = {**kit.auth(), "Idempotency-Key": "burst-1"}
        same = await asyncio.gather(
            *(kit.http.post("/api/v1/rides", json=body, headers=headers) for _ in range(8))
        )
        assert [a.status_code for a in same] == [201] * 8
        assert len({a.json()["id"] for a in same}) == 1
        assert sum(a.headers.get("idempotent-replayed") == "true" for a in same) == 7
        other = {**body, "priority": "urgent"}
        assert (
            await kit.http.post("/api/v1/rides", json=other, headers=headers)
        ).status_code == 422
        page = (await kit.http.get("/api/v1/rides", headers=kit.auth())).json()
        assert [r["id"] for r in page["items"]] == [same[0].json()["id"]]
