"""Slow clients do not hold connections: a deadline on each request head, a connection cap.

Raw sockets on loopback against the real server (uvicorn with the dispatcher's
protocol class), with a short deadline in the test's settings instead of long sleeps.
"""

from __future__ import annotations

import asyncio

from server_kit import DatabaseTarget, running
from slow_client import send_and_wait_close

from protocol.hospital_map import HospitalMap

HEAD_TIMEOUT_S = 0.2  # [s] the test servers' deadline for a request's headers


async def test_a_client_sending_headers_only_is_closed_within_the_deadline(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, header_timeout_s=HEAD_TIMEOUT_S) as kit:
        partial = b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nX-Slow: 1\r\n"  # no blank line
        ending = await send_and_wait_close(kit.port, partial, deadline_s=3.0)
        assert ending.closed_after_s is not None, "the connection was still open after 3 s"
        assert HEAD_TIMEOUT_S <= ending.closed_after_s < 2.0
        assert ending.status_line == "HTTP/1.1 408 Request Timeout"
        assert ending.received.endswith(b"request headers not sent in time")
        silent = await send_and_wait_close(kit.port, b"", deadline_s=3.0)
        assert silent.closed_after_s is not None and silent.closed_after_s < 2.0


async def test_the_next_request_on_a_kept_alive_connection_has_the_same_deadline(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, header_timeout_s=HEAD_TIMEOUT_S) as kit:
        whole = b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\n\r\n"
        ending = await send_and_wait_close(
            kit.port, whole + b"GET /healthz HTTP/1.1\r\n", deadline_s=3.0
        )
        assert ending.closed_after_s is not None and ending.closed_after_s < 2.0
        first, _, rest = ending.received.partition(b"\r\n")
        assert first == b"HTTP/1.1 200 OK" and b'{"status":"ok"}' in rest
        assert b"HTTP/1.1 408 Request Timeout" in rest


async def test_connections_beyond_the_cap_get_503(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, max_connections=2) as kit:
        held = [await asyncio.open_connection("127.0.0.1", kit.port) for _ in range(2)]
        try:
            request = b"GET /healthz HTTP/1.1\r\nHost: 127.0.0.1\r\nConnection: close\r\n\r\n"
            ending = await send_and_wait_close(kit.port, request, deadline_s=3.0)
            assert ending.status_line == "HTTP/1.1 503 Service Unavailable"
        finally:
            for _, writer in held:
                writer.close()
        for _ in range(100):  # until the server has seen the two close, 2 s at most
            ending = await send_and_wait_close(kit.port, request, deadline_s=3.0)
            if ending.status_line == "HTTP/1.1 200 OK":
                break
            await asyncio.sleep(0.02)
        assert ending.status_line == "HTTP/1.1 200 OK"
