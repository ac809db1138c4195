"""Request bodies within bounds (size, time) and the security headers on every answer."""

from __future__ import annotations

from collections.abc import AsyncIterator

from server_kit import DatabaseTarget, running
from slow_client import send_and_wait_close

from protocol.hospital_map import HospitalMap
from server.schemas import ErrorPublic

SECURITY = {
    "x-content-type-options": "nosniff",
    "x-frame-options": "DENY",
    "referrer-policy": "no-referrer",
}


async def test_a_chunked_body_over_the_limit_gets_413_not_400(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async def chunks() -> AsyncIterator[bytes]:  # no Content-Length: sent chunked
        yield b'{"pickup": "Lobby", "destination": "Ward A", "patient_ref": "'
        for _ in range(4):
            yield b"x" * 1000
        yield b'"}'

    async with running(database, ward, max_body_bytes=2048) as kit:
        headers = {**kit.auth(), "Content-Type": "application/json"}
        r = await kit.http.post("/api/v1/rides", content=chunks(), headers=headers)
        assert "content-length" not in r.request.headers
        assert r.status_code == 413
        assert ErrorPublic.model_validate(r.json()).message == "request body larger than 2048 bytes"
        small = {"pickup": "Lobby", "destination": "Ward A"}
        assert (
            await kit.http.post("/api/v1/rides", json=small, headers=kit.auth())
        ).status_code == 201


async def test_a_body_sent_too_slowly_gets_408_and_the_connection_is_closed(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, body_timeout_s=0.3) as kit:
        head = (
            "POST /api/v1/rides HTTP/1.1\r\nHost: 127.0.0.1\r\n"
            f"Authorization: Bearer {kit.tokens['staff']}\r\n"
            "Content-Type: application/json\r\nContent-Length: 100\r\n\r\n{"
        )
        ending = await send_and_wait_close(kit.port, head.encode(), deadline_s=3.0)
        assert ending.closed_after_s is not None, "the connection was still open after 3 s"
        assert ending.closed_after_s < 2.0
        assert ending.status_line == "HTTP/1.1 408 Request Timeout"
        assert b'"message": "request body not received within 0.3 s"' in ending.received


async def test_every_answer_carries_the_security_headers(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, max_body_bytes=2048) as kit:
        answers = [
            await kit.http.get("/healthz"),
            await kit.http.get("/api/v1/rides"),  # 401
            await kit.http.get("/api/v1/rides/123", headers=kit.auth()),  # 404
            await kit.http.get("/no/such/path"),
            await kit.http.post("/api/v1/rides", content=b"x" * 4096, headers=kit.auth()),
            await kit.http.get("/openapi.json"),
        ]
        assert [a.status_code for a in answers] == [200, 401, 404, 404, 413, 200]
        for answer in answers:
            assert {k: answer.headers.get(k) for k in SECURITY} == SECURITY, answer.url
            csp = answer.headers["content-security-policy"]
            assert "default-src 'none'" in csp and "frame-ancestors 'none'" in csp
            assert "server" not in answer.headers  # no name and version for scanners
