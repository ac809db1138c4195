"""Sign-in through OpenID Connect against a provider started by the test on loopback."""

from __future__ import annotations

from urllib.parse import parse_qs, urlsplit

import httpx
from joserfc.jwk import RSAKey
from server_kit import DatabaseTarget, Kit, free_port, running

from protocol.hospital_map import HospitalMap
from tests.oidc_provider import CLIENT_ID, CLIENT_SECRET, Provider, oidc_provider, oidc_settings


async def sign_in(kit: Kit, provider: Provider) -> httpx.Response:
    """What a browser does: the dispatcher's redirect, the provider's, then the callback."""
    start = await kit.http.get("/api/v1/auth/oidc/login")
    assert start.status_code == 302, start.text
    to_provider = start.headers["location"]
    assert to_provider.startswith(f"{provider.issuer}/authorize?")
    async with httpx.AsyncClient() as browser:
        back = await browser.get(to_provider)
    assert back.status_code == 307, back.text
    callback = urlsplit(back.headers["location"])
    assert callback.path == "/api/v1/auth/oidc/callback"
    return await kit.http.get(f"{callback.path}?{callback.query}")


async def test_a_person_signs_in_through_the_provider_and_gets_the_mapped_role(
    database: DatabaseTarget, ward: HospitalMap
) -> None:
    async with (
        oidc_provider() as provider,
        running(database, ward, **oidc_settings(provider)) as kit,
    ):
        provider.claims = {"sub": "u-1001", "preferred_username": "Carol", "groups": ["nurses"]}
        first = await sign_in(kit, provider)
        assert first.status_code == 200, first.text
        signed = first.json()
        assert (signed["username"], signed["role"], signed["token_type"]) == (
            "carol",
            "staff",
            "bearer",
        )
        auth = {"Authorization": f"Bearer {signed['access_token']}"}
        me = (await kit.http.get("/api/v1/auth/me", headers=auth)).json()
        assert (me["username"], me["role"]) == ("carol", "staff")
        ride = await kit.http.post(
            "/api/v1/rides", json={"pickup": "Lobby", "destination": "Ward A"}, headers=auth
        )
        assert ride.status_code == 201, ride.text
        detail = (await kit.http.get(f"/api/v1/rides/{ride.json()['id']}", headers=auth)).json()
        assert detail["events"][0]["actor"] == "user:carol"
        # the provider's role claim decides at every sign-in
        provider.claims["groups"] = ["nurses", "towfleet-admins"]
        again = (await sign_in(kit, provider)).json()
        assert (again["username"], again["role"]) == ("carol", "admin")
        users = await kit.http.get(
            "/api/v1/users", headers={"Authorization": f"Bearer {again['access_token']}"}
        )
        assert [(u["username"], u["role"], u["sign_in"]) for u in users.json()] == [
            ("carol", "admin", "oidc")
        ]


async def test_no_role_a_replayed_state_and_a_forged_token_are_refused(
    sqlite_only: DatabaseTarget, ward: HospitalMap
) -> None:
    async with (
        oidc_provider() as provider,
        running(sqlite_only, ward, **oidc_settings(provider)) as kit,
    ):
        provider.claims = {"sub": "u-7", "preferred_username": "dave", "groups": ["porters"]}
        no_role = await sign_in(kit, provider)
        assert no_role.status_code == 403
        assert no_role.json()["detail"] == (
            "your identity provider account has no TowFleet role: claim 'groups' holds "
            "'porters', and the values that give a role are 'towfleet-admins', 'nurses'; "
            "ask your IT department to add you to one"
        )
        provider.claims["groups"] = "nurses"  # a single string is a claim value too
        start = await kit.http.get("/api/v1/auth/oidc/login")
        async with httpx.AsyncClient() as browser:
            back = urlsplit((await browser.get(start.headers["location"])).headers["location"])
        ok = await kit.http.get(f"{back.path}?{back.query}")
        assert ok.status_code == 200 and ok.json()["role"] == "staff"
        replay = await kit.http.get(f"{back.path}?{back.query}")
        assert replay.status_code == 401
        assert "unknown or took longer than 10 minutes" in replay.json()["detail"]
        state = parse_qs(back.query)["state"][0]
        assert len(state) >= 32

        start = await kit.http.get("/api/v1/auth/oidc/login")
        started = parse_qs(urlsplit(start.headers["location"]).query)["state"][0]
        bogus = await kit.http.get(f"/api/v1/auth/oidc/callback?code=made-up&state={started}")
        assert bogus.status_code == 401
        assert bogus.json()["detail"] == (
            "the identity provider refused the sign-in code: invalid_grant"
        )

        provider.sign_with = RSAKey.generate_key(2048, private=True)
        forged = await sign_in(kit, provider)
        assert forged.status_code == 401
        assert forged.json()["detail"].startswith("the identity provider's ID token is not valid")
        denied = await kit.http.get(
            "/api/v1/auth/oidc/callback?error=access_denied&error_description=user+cancelled"
        )
        assert denied.status_code == 401
        assert denied.json()["detail"] == (
            "the identity provider did not sign you in: user cancelled"
        )


async def test_without_a_provider_the_oidc_routes_say_it_is_not_configured(
    sqlite_only: DatabaseTarget, ward: HospitalMap
) -> None:
    async with running(sqlite_only, ward) as kit:
        r = await kit.http.get("/api/v1/auth/oidc/login")
        assert r.status_code == 404
        assert "OpenID Connect sign-in is not configured" in r.json()["message"]


async def test_a_provider_that_does_not_answer_is_a_502_naming_it(
    sqlite_only: DatabaseTarget, ward: HospitalMap
) -> None:
    issuer = f"http://127.0.0.1:{free_port()}"  # nothing listens there
    settings = {"oidc_issuer": issuer, "oidc_client_id": CLIENT_ID}
    async with running(sqlite_only, ward, oidc_client_secret=CLIENT_SECRET, **settings) as kit:
        r = await kit.http.get("/api/v1/auth/oidc/login")
        assert r.status_code == 502
        assert r.json()["detail"].startswith(
            f"identity provider: GET {issuer}/.well-known/openid-configuration failed"
        )
