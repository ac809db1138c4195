"""A session ends on time, its open event stream closes when it is signed out, and
ended sessions are deleted."""

from __future__ import annotations

import asyncio
from datetime import timedelta

import pytest
from server_kit import DatabaseTarget, Kit, running
from sqlalchemy import select, update
from websockets.asyncio.client import connect
from websockets.exceptions import ConnectionClosed

from protocol.hospital_map import HospitalMap
from server.accounts import create_user, disable_user
from server.db.models import SignInFailure, UserSession, utcnow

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


async def _session_ids(kit: Kit) -> set[str]:
    async with kit.dispatcher.db.read() as session:
        return set((await session.scalars(select(UserSession.id))).all())


@pytest.mark.slow
async def test_the_dispatcher_purges_ended_sessions_and_forgotten_failures(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(
        database,
        ward,
        session_retention_hours=0.0,
        session_purge_interval_s=0.2,
        login_lockout_s=60,
        login_slowdown_s=0,
    ) as kit:
        async with kit.dispatcher.db.write() as session:
            await create_user(session, "gil", role="staff", password=PASSWORD)
        bearers = []
        for _ in range(3):
            r = await kit.http.post(
                "/api/v1/auth/login", json={"username": "gil", "password": PASSWORD}
            )
            bearers.append(r.json()["access_token"])
        ids = [b.split("_")[1] for b in bearers]
        for name in ("ghost", "ghost-locked"):
            wrong = {"username": name, "password": "not the password"}
            assert (await kit.http.post("/api/v1/auth/login", json=wrong)).status_code == 401
        signed_out = await kit.http.post(
            "/api/v1/auth/logout", headers={"Authorization": f"Bearer {bearers[0]}"}
        )
        assert signed_out.status_code == 204
        long_ago = utcnow() - timedelta(minutes=5)
        async with kit.dispatcher.db.write() as session:
            await session.execute(
                update(UserSession).where(UserSession.id == ids[1]).values(expires_at=long_ago)
            )
            await session.execute(update(SignInFailure).values(last_failed_at=long_ago))
            await session.execute(
                update(SignInFailure)
                .where(SignInFailure.username == "ghost-locked")
                .values(locked_until=utcnow() + timedelta(minutes=5))
            )
        async with asyncio.timeout(5):
            while await _session_ids(kit) != {ids[2]}:
                await asyncio.sleep(0.05)
        async with kit.dispatcher.db.read() as session:
            failures = set((await session.scalars(select(SignInFailure.username))).all())
        assert failures == {"ghost-locked"}  # a lock in force is kept
        live = await kit.http.get(
            "/api/v1/auth/me", headers={"Authorization": f"Bearer {bearers[2]}"}
        )
        assert live.status_code == 200 and live.json()["username"] == "gil"
        gone = await kit.http.get(
            "/api/v1/auth/me", headers={"Authorization": f"Bearer {bearers[1]}"}
        )
        assert gone.status_code == 401
