"""Bearer tokens: only hashes stored, constant-time check, roles, bootstrap, revocation."""

from __future__ import annotations

import pytest
from server_kit import DatabaseTarget
from sqlalchemy import select

from server.db.models import ApiToken
from server.domain.errors import Forbidden, InvalidRequest, Unauthenticated
from server.security import (
    Principal,
    TokenCache,
    authenticate_token,
    create_token,
    hash_token,
    require_role,
    revoke_token,
    store_bootstrap_token,
)


async def test_a_token_is_stored_as_its_hash_and_authenticates_to_its_role(
    database: DatabaseTarget,
) -> None:
    db = database.database()
    try:
        await db.migrate()
        async with db.write() as session:
            row, token = await create_token(session, role="agent", robot_id="tow-7", label="bay 3")
        assert token.startswith(f"tft_{row.id}_") and len(token) == 4 + 12 + 1 + 43
        async with db.read() as session:
            stored = (await session.scalars(select(ApiToken))).all()
            assert [t.token_hash for t in stored] == [hash_token(token)]
            assert all(token not in (t.token_hash, t.id, t.label) for t in stored)
            principal = await authenticate_token(session, token)
        assert principal == Principal(role="agent", robot_id="tow-7", token_id=row.id)
        assert principal.actor == "agent:tow-7"
    finally:
        await db.dispose()


async def test_wrong_missing_and_revoked_tokens_are_unauthenticated(
    database: DatabaseTarget,
) -> None:
    db = database.database()
    try:
        await db.migrate()
        async with db.write() as session:
            row, token = await create_token(session, role="staff")
        forged = token[:-4] + ("AAAA" if not token.endswith("AAAA") else "BBBB")
        async with db.read() as session:
            for bad in (None, "", forged, "tft_000000000000_" + "x" * 43, "x" * 300):
                with pytest.raises(Unauthenticated, match="a valid bearer token is required"):
                    await authenticate_token(session, bad)
        async with db.write() as session:
            assert await revoke_token(session, row.id)
        async with db.read() as session:
            with pytest.raises(Unauthenticated):
                await authenticate_token(session, token)
    finally:
        await db.dispose()


async def test_the_bootstrap_admin_token_works_until_it_is_unset(
    database: DatabaseTarget,
) -> None:
    db = database.database()
    secret = "bootstrap-" + "s" * 30
    try:
        await db.migrate()
        async with db.write() as session:
            await store_bootstrap_token(session, secret)
        async with db.read() as session:
            assert (await authenticate_token(session, secret)).role == "admin"
        async with db.write() as session:
            await store_bootstrap_token(session, None)
        async with db.read() as session:
            with pytest.raises(Unauthenticated):
                await authenticate_token(session, secret)
        async with db.write() as session:
            with pytest.raises(InvalidRequest, match="at least 24 characters"):
                await store_bootstrap_token(session, "short")
    finally:
        await db.dispose()


def test_admin_may_do_what_staff_may_and_an_agent_token_neither() -> None:
    staff = Principal("staff", None, "s1")
    admin = Principal("admin", None, "a1")
    agent = Principal("agent", "tow-1", "g1")
    assert require_role(admin, "staff") is admin
    with pytest.raises(Forbidden, match="needs the admin role; the token is staff"):
        require_role(staff, "admin")
    with pytest.raises(Forbidden, match="the token is agent"):
        require_role(agent, "staff")


def test_token_creation_checks_the_role_and_robot(tmp_path) -> None:  # type: ignore[no-untyped-def]
    import asyncio

    async def attempt(**kwargs: object) -> None:
        db = DatabaseTarget(f"sqlite:///{tmp_path / 't.db'}").database()
        try:
            await db.migrate()
            async with db.write() as session:
                await create_token(session, **kwargs)  # type: ignore[arg-type]
        finally:
            await db.dispose()

    with pytest.raises(InvalidRequest, match="an agent token needs --robot ID"):
        asyncio.run(attempt(role="agent"))
    with pytest.raises(InvalidRequest, match="a staff token is not tied to a robot"):
        asyncio.run(attempt(role="staff", robot_id="r1"))
    with pytest.raises(InvalidRequest, match="unknown role 'root'"):
        asyncio.run(attempt(role="root"))


def test_a_cached_token_expires_ttl_s_after_it_was_verified() -> None:
    now = 100.0
    cache = TokenCache(ttl_s=10.0, clock=lambda: now)
    staff = Principal("staff", None, "s")
    cache.put("t", staff)
    now = 109.999
    assert cache.get("t") == staff
    assert cache.get("other") is None
    now = 110.0  # a revoked token works on for at most ttl_s
    assert cache.get("t") is None
    cache = TokenCache(ttl_s=0.0, clock=lambda: now)
    cache.put("t", staff)
    assert cache.get("t") is None  # no TTL: nothing is cached


def test_a_verification_under_way_at_sign_out_does_not_cache_the_session_again() -> None:
    """A tab's own request read the session just before its sign-out was written; its
    put came after the drop and kept the signed-out bearer working for 10 s (a ride
    went through after a 204 from /auth/logout)."""
    now = 100.0
    cache = TokenCache(ttl_s=10.0, clock=lambda: now)
    nurse = Principal("staff", None, "session:s1", username="nurse")
    cache.put("bearer", nurse)
    cache.drop("bearer")  # POST /auth/logout
    cache.put("bearer", nurse)  # the late verification
    assert cache.get("bearer") is None
    cache.put("other", nurse)  # other tokens are cached as before
    assert cache.get("other") == nurse
    now = 110.0  # past the TTL the database alone decides again
    cache.put("bearer", nurse)
    assert cache.get("bearer") == nurse
