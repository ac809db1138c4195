"""Every error answers ``ErrorPublic`` (``detail`` and ``message``), located where it was sent."""

from __future__ import annotations

import re
from pathlib import Path

from server_kit import DatabaseTarget, running
from slow_client import send_and_wait_close

from protocol.hospital_map import HospitalMap
from server.schemas import ErrorPublic

API_DOC = Path(__file__).resolve().parents[3] / "docs" / "api.md"


async def test_each_kind_of_error_has_a_detail_and_a_message(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward) as kit:
        robot = {"id": "tow-1", "name": "Tow 1"}  # registered, its agent not connected
        assert (
            await kit.http.post("/api/v1/robots", json=robot, headers=kit.auth("admin"))
        ).is_success
        answers = {
            401: await kit.http.get("/api/v1/rides"),
            403: await kit.http.post(
                "/api/v1/robots", json={"id": "x", "name": "x"}, headers=kit.auth()
            ),
            404: await kit.http.get("/api/v1/robots/nope", headers=kit.auth()),
            405: await kit.http.delete("/api/v1/rides", headers=kit.auth()),
            409: await kit.http.post("/api/v1/robots/tow-1/pause", headers=kit.auth()),
            422: await kit.http.post("/api/v1/rides", json={"pickup": "Lobby"}, headers=kit.auth()),
        }
        messages = {
            code: ErrorPublic.model_validate(r.json()).message for code, r in answers.items()
        }
        assert {code: r.status_code for code, r in answers.items()} == {c: c for c in answers}
        assert messages == {
            401: "a valid bearer token is required",
            403: "this needs the admin role; the token is staff",
            404: "robot nope not found",
            405: "DELETE is not served here; use GET, POST",
            409: "robot tow-1 is not connected; the command cannot be delivered",
            422: "destination: Field required",
        }


async def test_a_405_lists_every_method_its_path_serves_in_allow(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward) as kit:
        rides = await kit.http.options("/api/v1/rides", headers=kit.auth())
        assert rides.status_code == 405 and rides.headers["allow"] == "GET, POST"
        assert rides.json()["message"] == "OPTIONS is not served here; use GET, POST"
        cancel = await kit.http.get("/api/v1/rides/7/cancel", headers=kit.auth())
        assert cancel.status_code == 405 and cancel.headers["allow"] == "POST"


async def test_query_parameters_the_service_refuses_are_located_in_the_query(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward) as kit:
        cursor = await kit.http.get("/api/v1/rides?cursor=bm9wZQ", headers=kit.auth())
        assert cursor.status_code == 422
        assert cursor.json() == {
            "detail": [
                {
                    "loc": ["query", "cursor"],
                    "msg": "not a cursor returned by this API",
                    "type": "value_error",
                }
            ],
            "message": "cursor: not a cursor returned by this API",
        }
        preview = await kit.http.get(
            "/api/v1/routes/preview", params={"from": "Lobby", "to": "Mars"}, headers=kit.auth()
        )
        assert preview.status_code == 422
        body = ErrorPublic.model_validate(preview.json())
        assert body.message.startswith("to: unknown station 'Mars' (known: ")


async def test_a_malformed_request_gets_the_documented_400(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward) as kit:
        ending = await send_and_wait_close(kit.port, b"NOT HTTP AT ALL\r\n\r\n", deadline_s=3.0)
        assert ending.status_line == "HTTP/1.1 400 Bad Request"
        assert ending.received.endswith(b"Invalid HTTP request received.")
    documented = set(re.findall(r"^\| (\d{3})\b", _errors_section(), re.MULTILINE))
    assert documented == {
        "400",
        "401",
        "403",
        "404",
        "405",
        "408",
        "409",
        "413",
        "422",
        "429",
        "503",
    }


def _errors_section() -> str:
    text = API_DOC.read_text()
    return text.split("\n## Errors\n", 1)[1].split("\n## ", 1)[0]
