"""A dashboard tab signs in through the hospital's identity provider (the person signs
in in a new browser tab; the dashboard claims the session), and sign-ins through the
dashboard are limited per browser address, against the real dispatcher on loopback."""

from __future__ import annotations

import asyncio
import re
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from cli.bench.browser_pages import CHROMIUM, CHROMIUM_ARGS
from protocol.hospital_map import HospitalMap
from tests.oidc_provider import Provider, oidc_provider, oidc_settings
from tests.web.demo_kit import eventually
from tests.web.live_dispatcher import LiveDispatcher, free_port, live_dispatcher
from tests.web.test_app import browser_session, ride_actors, rides_of, serving, sign_in
from tests.web.test_client_session import until_refused
from tests.web.test_sync import wait_for
from web.app import Dashboard
from web.client import ApiError, DispatcherClient


@pytest.fixture
async def provider() -> AsyncIterator[Provider]:
    async with oidc_provider() as running:
        yield running


@pytest.fixture
async def live(
    tmp_path: Path, small_map: HospitalMap, provider: Provider
) -> AsyncIterator[LiveDispatcher]:
    def settings(tokens: dict[str, str]) -> dict[str, Any]:
        return {
            **oidc_settings(provider),
            "oidc_provider_name": "St Mary's account",
            # the dashboard's viewer token may forward browsers' addresses
            "trusted_proxy_tokens": tokens["viewer"],
            "auth_failures_per_s": 0.01,
            "auth_failure_burst": 3,
            "login_slowdown_s": 0.0,
        }

    async with live_dispatcher(tmp_path, small_map, settings=settings) as dispatcher:
        yield dispatcher


def link_of(html: str) -> str:
    match = re.search(r"href='([^']+)' target='_blank'", html)
    assert match is not None, html
    return match.group(1).replace("&amp;", "&")


@pytest.mark.slow
async def test_a_tab_signs_in_through_the_provider_in_another_browser_tab(
    live: LiveDispatcher, provider: Provider
) -> None:
    provider.claims = {"sub": "u-5", "preferred_username": "nina", "groups": ["nurses"]}
    dashboard = Dashboard(
        live.url, port=free_port(), render_hz=30, viewer_token=live.tokens["viewer"]
    )
    async with (
        serving(dashboard),
        browser_session(dashboard) as tab,
        browser_session(dashboard) as other,
    ):
        await wait_for(lambda: tab.sign_in.provider.visible and other.sign_in.provider.visible)
        assert "Sign in with St Mary&#x27;s account" in tab.sign_in.provider.content
        url = link_of(tab.sign_in.provider.content)
        assert url.startswith(f"{live.url}/api/v1/auth/oidc/login?handoff=")
        assert url != link_of(other.sign_in.provider.content)  # one nonce per tab
        assert tab.controls is None
        async with httpx.AsyncClient(follow_redirects=True) as new_browser_tab:
            page = await new_browser_tab.get(url)
        assert page.status_code == 200 and "Signed in as nina" in page.text
        await wait_for(lambda: tab.controls is not None)
        assert tab.signed_in is not None and (tab.signed_in.username, tab.signed_in.role) == (
            "nina",
            "staff",
        )
        assert "Signed in as <b>nina</b>" in tab.sign_in.who.content
        assert not tab.sign_in.provider.visible
        assert other.controls is None  # the other tab's link was not used
        bearer = tab.session.bearer
        assert bearer is not None and bearer.startswith("tfs_")
        async with httpx.AsyncClient(base_url=live.url) as http:
            auth = {"Authorization": f"Bearer {bearer}"}
            body = {"pickup": "Ward A bed 1", "destination": "Radiology"}
            ride = await http.post("/api/v1/rides", json=body, headers=auth)
            assert ride.status_code == 201, ride.text
            detail = (await http.get(f"/api/v1/rides/{ride.json()['id']}", headers=auth)).json()
        assert detail["events"][0]["actor"] == "user:nina"
        # signing out offers a fresh link to the next person at the desk
        await asyncio.to_thread(tab.sign_out)
        await until_refused(live, bearer)
        await wait_for(lambda: tab.sign_in.provider.visible)
        assert link_of(tab.sign_in.provider.content) != url


@pytest.mark.slow
async def test_a_person_the_provider_gives_no_role_sees_why_and_a_new_link(
    live: LiveDispatcher, provider: Provider
) -> None:
    provider.claims = {"sub": "u-6", "preferred_username": "pat", "groups": ["porters"]}
    dashboard = Dashboard(
        live.url, port=free_port(), render_hz=30, viewer_token=live.tokens["viewer"]
    )
    async with serving(dashboard), browser_session(dashboard) as tab:
        await wait_for(lambda: tab.sign_in.provider.visible)
        url = link_of(tab.sign_in.provider.content)
        async with httpx.AsyncClient(follow_redirects=True) as new_browser_tab:
            page = await new_browser_tab.get(url)
        assert page.status_code == 403 and "Not signed in" in page.text
        await wait_for(lambda: "has no TowFleet role" in tab.sign_in.error.content)
        assert "not signed in: your identity provider account has no TowFleet role" in (
            tab.sign_in.error.content
        )
        await wait_for(lambda: link_of(tab.sign_in.provider.content) != url)
        assert tab.controls is None and tab.session.bearer is None


@pytest.mark.slow
async def test_a_burst_from_one_browser_does_not_lock_out_another_at_the_same_dashboard(
    live: LiveDispatcher,
) -> None:
    dashboard = Dashboard(
        live.url, port=free_port(), render_hz=30, viewer_token=live.tokens["viewer"]
    )
    async with (
        serving(dashboard),
        browser_session(dashboard) as first,
        browser_session(dashboard) as second,
    ):
        # both tabs connect from 127.0.0.1: give each its own browser address
        first.browser_address, second.browser_address = "10.0.0.1", "10.0.0.2"
        reasons = [await sign_in(first, "alice", f"guess number {i}") for i in range(4)]
        assert reasons[:3] == ["wrong username or password"] * 3
        assert reasons[3] is not None
        assert "too many refused credentials from 10.0.0.1" in reasons[3]
        # the other browser's typo is a typo, not "too many from the dashboard's address"
        assert await sign_in(second, "root", "root-pass-phrasee") == "wrong username or password"
        assert await sign_in(second, "root") is None
        assert second.controls is not None


@pytest.mark.slow
async def test_a_forged_forwarded_address_from_an_ordinary_client_is_ignored(
    live: LiveDispatcher,
) -> None:
    async with DispatcherClient(live.url, token=None) as client:
        codes = []
        for i in range(4):
            try:
                # the staff token is not a trusted proxy: its header counts for nothing
                await client.login(
                    "alice",
                    "wrong guess again",
                    proxy_token=live.tokens["staff"],
                    browser_address=f"10.9.9.{i}",
                )
            except ApiError as exc:
                codes.append((exc.status_code, exc.reason))
        assert [c for c, _ in codes] == [401, 401, 401, 429]
        assert "too many refused credentials from 127.0.0.1" in codes[3][1]


@pytest.mark.browser
@pytest.mark.skipif(not CHROMIUM.exists(), reason=f"{CHROMIUM} is not installed")
async def test_in_chromium_the_link_opens_the_provider_and_the_page_signs_in(
    live: LiveDispatcher, provider: Provider
) -> None:
    """A click on the link, a new browser tab through the provider, and the first tab
    shows the person's controls; a ride requested there names them."""
    from playwright.async_api import async_playwright

    provider.claims = {"sub": "u-8", "preferred_username": "nina", "groups": ["nurses"]}
    dashboard = Dashboard(live.url, port=free_port(), viewer_token=live.tokens["viewer"])
    async with asyncio.timeout(180), serving(dashboard), async_playwright() as pw:
        browser = await pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            page = await browser.new_page(viewport={"width": 1024, "height": 640})
            await page.goto(dashboard.url)
            link = page.get_by_role("link", name="Sign in with St Mary's account")
            await link.wait_for(timeout=60_000)
            assert await page.get_by_role("button", name="Request ride").count() == 0
            async with page.context.expect_page() as opened:
                await link.click()
            signed_tab = await opened.value
            await signed_tab.get_by_role("heading", name="Signed in as nina").wait_for(
                timeout=30_000
            )
            await page.get_by_text("Signed in as").wait_for(timeout=30_000)
            assert "nina" in await page.get_by_text("Signed in as").inner_text()
            rides_tab = page.get_by_role("tab", name="Rides")
            await rides_tab.wait_for(timeout=30_000)
            await rides_tab.click()
            request = page.get_by_role("button", name="Request ride")
            await request.wait_for(timeout=30_000)
            assert await link.count() == 0  # the spent link is gone
            await signed_tab.close()
            await eventually(lambda: _enabled(request), timeout_s=30)
            await request.click()
            await eventually(lambda: _has_ride(live), timeout_s=30)
        finally:
            await browser.close()
    (ride,) = await rides_of(live)
    assert "user:nina" in await ride_actors(live, ride["id"])


async def _enabled(button: Any) -> bool:
    return bool(await button.is_enabled())


async def _has_ride(live: LiveDispatcher) -> bool:
    return len(await rides_of(live)) == 1
