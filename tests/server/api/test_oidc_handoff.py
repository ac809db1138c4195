"""A dashboard tab's OpenID Connect sign-in: register a handoff, the person signs in in
another browser tab, the dashboard claims the session with its own credential."""

from __future__ import annotations

import httpx
import pytest
from server_kit import DatabaseTarget, Kit, running
from sqlalchemy import select

from protocol.hospital_map import HospitalMap
from server.db.models import UserSession
from server.handoffs import BOUND_TTL_S, HandoffStore
from tests.oidc_provider import oidc_provider, oidc_settings


async def browse(kit: Kit, login_url: str) -> httpx.Response:
    """A browser tab: the dispatcher's redirect, the provider's, then the callback page."""
    async with httpx.AsyncClient(follow_redirects=True) as browser:
        return await browser.get(login_url)


async def claim(kit: Kit, nonce: str, role: str = "viewer") -> httpx.Response:
    return await kit.http.post(f"/api/v1/auth/oidc/handoffs/{nonce}/claim", headers=kit.auth(role))


async def handoff(kit: Kit) -> dict[str, str]:
    r = await kit.http.post("/api/v1/auth/oidc/handoffs", headers=kit.auth("viewer"))
    assert r.status_code == 201, r.text
    return r.json()  # type: ignore[no-any-return]


@pytest.mark.slow
async def test_a_dashboard_claims_the_session_of_a_person_who_signed_in_in_another_tab(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with (
        oidc_provider() as provider,
        running(
            database, ward, oidc_provider_name="St Mary's account", **oidc_settings(provider)
        ) as kit,
    ):
        provider.claims = {"sub": "u-42", "preferred_username": "nina", "groups": ["nurses"]}
        started = await handoff(kit)
        assert started["provider_name"] == "St Mary's account"
        assert len(started["nonce"]) >= 40  # 32 random bytes
        assert started["login_url"] == (
            f"{kit.url}/api/v1/auth/oidc/login?handoff={started['nonce']}"
        )
        pending = await claim(kit, started["nonce"])
        assert pending.status_code == 200 and pending.json() == {
            "status": "pending",
            "session": None,
        }
        page = await browse(kit, started["login_url"])
        assert page.status_code == 200
        assert page.headers["content-type"].startswith("text/html")
        assert "<h1>Signed in as nina</h1>" in page.text
        assert "You may close this tab." in page.text
        assert "tfs_" not in page.text  # the bearer goes to the dashboard only
        # another credential cannot take it, and learns nothing
        stolen = await claim(kit, started["nonce"], role="staff")
        assert stolen.status_code == 404
        assert stolen.json()["detail"].startswith("no such sign-in handoff")
        got = await claim(kit, started["nonce"])
        assert got.status_code == 200, got.text
        body = got.json()
        assert body["status"] == "signed_in"
        assert (body["session"]["username"], body["session"]["role"]) == ("nina", "staff")
        auth = {"Authorization": f"Bearer {body['session']['access_token']}"}
        ride = await kit.http.post(
            "/api/v1/rides", json={"pickup": "Lobby", "destination": "Ward A"}, headers=auth
        )
        assert ride.status_code == 201, ride.text
        detail = (await kit.http.get(f"/api/v1/rides/{ride.json()['id']}", headers=auth)).json()
        assert detail["events"][0]["actor"] == "user:nina"
        again = await claim(kit, started["nonce"])  # one-time
        assert again.status_code == 404
        reused = await browse(kit, started["login_url"])  # the link is spent too
        assert reused.status_code == 404 and "no such sign-in handoff" in reused.text


@pytest.mark.slow
async def test_a_refusal_reaches_the_dashboard_and_a_made_up_handoff_is_refused(
    sqlite_only: DatabaseTarget, ward: HospitalMap
) -> None:
    async with (
        oidc_provider() as provider,
        running(sqlite_only, ward, **oidc_settings(provider)) as kit,
    ):
        provider.claims = {"sub": "u-9", "preferred_username": "pat", "groups": ["porters"]}
        started = await handoff(kit)
        page = await browse(kit, started["login_url"])
        assert page.status_code == 403
        assert "<h1>Not signed in</h1>" in page.text
        assert "has no TowFleet role" in page.text
        refused = await claim(kit, started["nonce"])
        assert refused.status_code == 403
        assert refused.json()["detail"].startswith(
            "your identity provider account has no TowFleet role: claim 'groups' holds 'porters'"
        )
        made_up = "A" * 43
        login = await kit.http.get(f"/api/v1/auth/oidc/login?handoff={made_up}")
        assert login.status_code == 404 and "no such sign-in handoff" in login.text
        assert (await claim(kit, made_up)).status_code == 404
        anonymous = await kit.http.post("/api/v1/auth/oidc/handoffs")
        assert anonymous.status_code == 401


async def test_without_a_provider_no_handoff_is_registered(
    sqlite_only: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(sqlite_only, ward) as kit:
        r = await kit.http.post("/api/v1/auth/oidc/handoffs", headers=kit.auth("viewer"))
        assert r.status_code == 404
        assert "OpenID Connect sign-in is not configured" in r.json()["detail"]


class Clock:
    def __init__(self) -> None:
        self.now_s = 0.0

    def __call__(self) -> float:
        return self.now_s


@pytest.mark.slow
async def test_a_session_its_dashboard_never_claims_is_revoked(
    sqlite_only: DatabaseTarget, ward: HospitalMap
) -> None:
    async with (
        oidc_provider() as provider,
        running(sqlite_only, ward, **oidc_settings(provider)) as kit,
    ):
        clock = Clock()
        kit.dispatcher.handoffs = HandoffStore(clock=clock)
        provider.claims = {"sub": "u-3", "preferred_username": "otto", "groups": ["nurses"]}
        started = await handoff(kit)
        assert (await browse(kit, started["login_url"])).status_code == 200
        clock.now_s += BOUND_TTL_S
        await handoff(kit)  # the next registration sweeps the expired ones
        async with kit.dispatcher.db.read() as session:
            rows = (await session.scalars(select(UserSession))).all()
        assert len(rows) == 1 and rows[0].revoked_at is not None
        assert (await claim(kit, started["nonce"])).status_code == 404
