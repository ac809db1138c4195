"""People sign in: login, me, logout, the audit's ``user:NAME``, slow-down and lock."""

from __future__ import annotations

import asyncio
import time
from datetime import UTC, datetime, timedelta

import pytest
from server_kit import DatabaseTarget, Kit, running

from protocol.hospital_map import HospitalMap
from server.accounts import create_user

PASSWORD = "correct horse battery staple"


async def add_user(kit: Kit, name: str, role: str, password: str = PASSWORD) -> None:
    async with kit.dispatcher.db.write() as session:
        await create_user(session, name, role=role, password=password)


async def login(kit: Kit, name: str, password: str = PASSWORD) -> dict[str, str]:
    r = await kit.http.post("/api/v1/auth/login", json={"username": name, "password": password})
    assert r.status_code == 200, r.text
    return r.json()  # type: ignore[no-any-return]


def bearer(token: str) -> dict[str, str]:
    return {"Authorization": f"Bearer {token}"}


async def test_a_person_signs_in_acts_under_their_name_and_signs_out(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, session_hours=2.0) as kit:
        await add_user(kit, "alice", "staff")
        before = datetime.now(UTC)
        signed = await login(kit, "alice")
        assert set(signed) == {"access_token", "token_type", "expires_at", "username", "role"}
        assert (signed["token_type"], signed["username"], signed["role"]) == (
            "bearer",
            "alice",
            "staff",
        )
        assert signed["access_token"].startswith("tfs_")
        expires = datetime.fromisoformat(signed["expires_at"])
        assert abs((expires - before) - timedelta(hours=2)) < timedelta(seconds=10)
        auth = bearer(signed["access_token"])
        me = (await kit.http.get("/api/v1/auth/me", headers=auth)).json()
        assert me == {"username": "alice", "role": "staff", "expires_at": signed["expires_at"]}
        body = {"pickup": "Lobby", "destination": "Ward A"}
        ride = await kit.http.post("/api/v1/rides", json=body, headers=auth)
        assert ride.status_code == 201, ride.text
        detail = (await kit.http.get(f"/api/v1/rides/{ride.json()['id']}", headers=auth)).json()
        assert detail["events"][0]["actor"] == "user:alice"
        # a staff member is not an admin
        resume = await kit.http.post("/api/v1/robots/tow-1/resume", headers=auth)
        assert resume.status_code == 403
        assert (await kit.http.post("/api/v1/auth/logout", headers=auth)).status_code == 204
        after = await kit.http.get("/api/v1/auth/me", headers=auth)
        assert after.status_code == 401
        assert after.json()["detail"] == (
            "the session has ended (expired or signed out); sign in again"
        )


async def test_machine_tokens_keep_working_and_are_not_signed_out(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward) as kit:
        me = (await kit.http.get("/api/v1/auth/me", headers=kit.auth("staff"))).json()
        assert me == {"username": None, "role": "staff", "expires_at": None}
        out = await kit.http.post("/api/v1/auth/logout", headers=kit.auth("admin"))
        assert out.status_code == 422
        assert "towfleet tokens revoke" in out.json()["message"]
        assert (await kit.http.get("/api/v1/robots", headers=kit.auth("viewer"))).status_code == 200
        ride = await kit.http.post(
            "/api/v1/rides",
            json={"pickup": "Lobby", "destination": "Ward A"},
            headers=kit.auth("viewer"),
        )
        assert ride.status_code == 403


async def test_failed_sign_ins_are_slowed_then_locked_and_admins_see_the_lock(
    sqlite_only: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(
        sqlite_only, ward, login_max_failures=3, login_lockout_s=600, login_slowdown_s=0.2
    ) as kit:
        await add_user(kit, "bob", "staff")
        await add_user(kit, "root", "admin")
        wrong = {"username": "bob", "password": "not the password"}
        waits = []
        for _ in range(2):
            t0 = time.monotonic()
            r = await kit.http.post("/api/v1/auth/login", json=wrong)
            waits.append(time.monotonic() - t0)
            assert r.status_code == 401
            assert r.json()["detail"] == "wrong username or password"
        assert waits[0] >= 0.2 and waits[1] >= 0.4, waits  # 0.2 s more per failure in a row
        locking = await kit.http.post("/api/v1/auth/login", json=wrong)
        assert locking.status_code == 429
        assert locking.headers["retry-after"] == "600"
        right = {"username": "bob", "password": PASSWORD}
        locked = await kit.http.post("/api/v1/auth/login", json=right)
        assert locked.status_code == 429  # the right password too, while locked
        assert 598 <= int(locked.headers["retry-after"]) <= 600
        assert "locked for" in locked.json()["message"]
        admin = bearer((await login(kit, "root"))["access_token"])
        users = {
            u["username"]: u for u in (await kit.http.get("/api/v1/users", headers=admin)).json()
        }
        until = datetime.fromisoformat(users["bob"]["locked_until"])
        assert timedelta(seconds=590) < until - datetime.now(UTC) <= timedelta(seconds=600)
        assert users["root"]["locked_until"] is None and users["root"]["role"] == "admin"
        unknown = await kit.http.post(
            "/api/v1/auth/login", json={"username": "nobody", "password": PASSWORD}
        )
        assert unknown.status_code == 401
        assert unknown.json()["detail"] == "wrong username or password"


async def test_concurrent_guesses_are_all_counted(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(database, ward, login_max_failures=3, login_slowdown_s=0) as kit:
        await add_user(kit, "gus", "staff")
        for name in ("gus", "ghost"):  # a name without an account is counted alike
            wrong = {"username": name, "password": "guess number one"}
            answers = await asyncio.gather(
                *(kit.http.post("/api/v1/auth/login", json=wrong, timeout=60) for _ in range(6))
            )
            codes = sorted(r.status_code for r in answers)
            # two failures, the third locks, and every other guess finds the lock
            assert codes == [401, 401] + [429] * 4, (name, codes)
        right = await kit.http.post(
            "/api/v1/auth/login", json={"username": "gus", "password": PASSWORD}
        )
        assert right.status_code == 429


async def _answers(kit: Kit, name: str, tries: int) -> list[tuple[int, str, str | None, float]]:
    """Status, detail (the name blanked), Retry-After and the time of each wrong try."""
    out = []
    for _ in range(tries):
        t0 = time.monotonic()
        r = await kit.http.post(
            "/api/v1/auth/login", json={"username": name, "password": "not the password"}
        )
        took = time.monotonic() - t0
        out.append(
            (
                r.status_code,
                r.json()["detail"].replace(name, "NAME"),
                r.headers.get("retry-after"),
                took,
            )
        )
    return out


@pytest.mark.slow
async def test_a_name_without_an_account_is_slowed_and_locked_like_one_with_an_account(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(
        database, ward, login_max_failures=3, login_lockout_s=600, login_slowdown_s=0.1
    ) as kit:
        await add_user(kit, "bob", "staff")
        await add_user(kit, "root", "admin")
        real = await _answers(kit, "bob", 4)
        made_up = await _answers(kit, "nobody", 4)
        assert [a[:3] for a in made_up] == [a[:3] for a in real]
        assert [a[:3] for a in real] == [
            (401, "wrong username or password", None),
            (401, "wrong username or password", None),
            (429, "too many failed sign-ins for 'NAME': the account is locked for 600 s "
             "more (an administrator can lift it with a new password)", "600"),
            (429, real[3][1], real[3][2]),
        ]  # fmt: skip
        assert real[3][1].startswith("too many failed sign-ins for 'NAME'")
        # the same slow-down: 0.1 s more per failure in a row, for both names
        for waits in (real, made_up):
            assert waits[0][3] >= 0.1 and waits[1][3] >= 0.2, (real, made_up)
        # the lock is per name: another name, real or not, still gets its own counts
        other = await kit.http.post(
            "/api/v1/auth/login", json={"username": "nobody2", "password": "not it at all"}
        )
        assert other.status_code == 401
        admin = bearer((await login(kit, "root"))["access_token"])
        users = {
            u["username"]: u for u in (await kit.http.get("/api/v1/users", headers=admin)).json()
        }
        assert set(users) == {"bob", "root"}  # a made-up name never becomes an account
        assert users["bob"]["locked_until"] is not None


@pytest.mark.slow
async def test_a_burst_of_made_up_names_is_limited_per_address(
    sqlite_only: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(
        sqlite_only, ward, login_slowdown_s=0, auth_failures_per_s=0.01, auth_failure_burst=3
    ) as kit:
        codes = []
        for i in range(5):
            r = await kit.http.post(
                "/api/v1/auth/login", json={"username": f"guess{i}", "password": "x" * 12}
            )
            codes.append(r.status_code)
        assert codes == [401, 401, 401, 429, 429], codes
        assert r.json()["detail"].startswith("too many refused credentials from 127.0.0.1")
