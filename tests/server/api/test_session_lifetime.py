"""A session ends on time, and its open event stream closes when it is signed out."""

from __future__ import annotations

import asyncio

import pytest
from server_kit import DatabaseTarget, running
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

from protocol.hospital_map import HospitalMap
from server.accounts import create_user, disable_user

PASSWORD = "correct horse battery staple"


async def test_an_expired_session_is_refused_even_while_cached(
    sqlite_only: DatabaseTarget, ward: HospitalMap
) -> None:
    # 1.8 s sessions, and a token cache that would trust the bearer for 60 s
    async with running(sqlite_only, ward, session_hours=0.0005, token_cache_ttl_s=60) as kit:
        async with kit.dispatcher.db.write() as session:
            await create_user(session, "erin", role="staff", password=PASSWORD)
        r = await kit.http.post(
            "/api/v1/auth/login", json={"username": "erin", "password": PASSWORD}
        )
        auth = {"Authorization": f"Bearer {r.json()['access_token']}"}
        assert (await kit.http.get("/api/v1/auth/me", headers=auth)).status_code == 200
        await asyncio.sleep(2.0)
        late = await kit.http.get("/api/v1/auth/me", headers=auth)
        assert late.status_code == 401
        assert "the session has ended" in late.json()["detail"]


async def test_signing_out_or_disabling_closes_the_persons_event_streams(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, token_cache_ttl_s=0.5) as kit:
        async with kit.dispatcher.db.write() as session:
            await create_user(session, "fay", role="staff", password=PASSWORD)
        tokens = []
        for _ in range(2):
            r = await kit.http.post(
                "/api/v1/auth/login", json={"username": "fay", "password": PASSWORD}
            )
            tokens.append(r.json()["access_token"])
        events = f"{kit.ws_url}/api/v1/events?token="
        async with (
            connect(events + tokens[0], proxy=None) as first,
            connect(events + tokens[1], proxy=None) as second,
        ):
            out = await kit.http.post(
                "/api/v1/auth/logout", headers={"Authorization": f"Bearer {tokens[0]}"}
            )
            assert out.status_code == 204
            with pytest.raises(ConnectionClosed) as closed:
                async with asyncio.timeout(5):
                    while True:
                        await first.recv()
            assert closed.value.rcvd is not None
            assert (closed.value.rcvd.code, closed.value.rcvd.reason) == (4401, "token revoked")
            async with kit.dispatcher.db.write() as session:
                await disable_user(session, "fay")
            with pytest.raises(ConnectionClosed) as closed:
                async with asyncio.timeout(5):
                    while True:
                        await second.recv()
            assert closed.value.rcvd is not None and closed.value.rcvd.code == 4401
