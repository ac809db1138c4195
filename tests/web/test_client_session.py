"""One browser tab's sign-in state (``web.session``): on its own with a clock, then
as two viser clients of one dashboard signing in against the real dispatcher."""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import AsyncIterator
from datetime import UTC, datetime, timedelta
from pathlib import Path

import httpx
import msgspec
import pytest
import viser
from websockets.asyncio.client import connect
from websockets.typing import Origin, Subprotocol

from cli.bench.viser_probe import CAMERA_REPORT
from protocol.hospital_map import HospitalMap
from tests.web.live_dispatcher import LiveDispatcher, free_port, live_dispatcher
from tests.web.test_app import browser_session, serving, sign_in
from tests.web.test_sync import wait_for
from tests.web.viser_wire import decode_frame, gui_labels
from web.app import Dashboard
from web.models import SignedIn
from web.session import ClientSession, end_message

T0 = datetime(2030, 1, 1, 8, 0, tzinfo=UTC)


def signed_in(name: str = "alice", role: str = "staff", *, hours: float = 8.0) -> SignedIn:
    return SignedIn(
        access_token=f"tfs_{name}", username=name, role=role, expires_at=T0 + timedelta(hours=hours)
    )


def test_a_tab_left_alone_for_the_idle_time_must_end() -> None:
    session = ClientSession(idle_timeout_s=900.0)
    assert session.due_end(now_s=10_000.0, now=T0) is None  # nobody signed in
    session.start(signed_in(), now_s=100.0)
    assert session.bearer == "tfs_alice"
    assert session.due_end(now_s=999.0, now=T0) is None  # 899 s idle
    session.touch(now_s=900.0)  # a ride request, a cancel, a preview
    assert session.idle_s(now_s=1799.0) == 899.0
    assert session.due_end(now_s=1799.0, now=T0) is None
    assert session.due_end(now_s=1800.0, now=T0) == "idle"
    ended = session.end("idle")
    assert ended is not None and (ended.username, ended.bearer) == ("alice", "tfs_alice")
    assert session.bearer is None and session.end("idle") is None  # ends once


def test_the_dispatchers_expiry_of_the_bearer_ends_the_session() -> None:
    session = ClientSession(idle_timeout_s=3600.0)
    session.start(signed_in(hours=1.0), now_s=0.0)
    assert session.due_end(now_s=10.0, now=T0 + timedelta(minutes=59)) is None
    assert session.due_end(now_s=10.0, now=T0 + timedelta(hours=1)) == "expired"


def test_signing_in_again_hands_back_the_previous_bearer_to_revoke() -> None:
    session = ClientSession()
    assert session.start(signed_in("alice"), now_s=0.0) is None
    previous = session.start(signed_in("bob", "admin"), now_s=1.0)
    assert previous is not None and previous.bearer == "tfs_alice"
    assert session.signed_in is not None and session.signed_in.is_admin


def test_a_late_401_for_an_old_bearer_does_not_end_a_newer_sign_in() -> None:
    session = ClientSession()
    session.start(signed_in("alice"), now_s=0.0)
    session.start(signed_in("bob"), now_s=1.0)
    assert session.end("revoked", bearer="tfs_alice") is None
    assert session.bearer == "tfs_bob"
    ended = session.end("revoked", bearer="tfs_bob")
    assert ended is not None and ended.reason == "revoked"


def test_end_messages_say_why_in_minutes_or_seconds() -> None:
    assert end_message("idle", idle_timeout_s=900.0) == "Signed out after 15 min without activity."
    assert end_message("idle", idle_timeout_s=2.0) == "Signed out after 2 s without activity."
    assert end_message("expired", idle_timeout_s=900.0) == "Your sign-in expired; sign in again."


def test_an_idle_time_out_must_be_positive() -> None:
    with pytest.raises(ValueError, match="idle_timeout_s must be positive, got 0"):
        ClientSession(idle_timeout_s=0.0)


# Two browser tabs of one dashboard against the real dispatcher, with real accounts.


@pytest.fixture
async def live(tmp_path: Path, small_map: HospitalMap) -> AsyncIterator[LiveDispatcher]:
    async with live_dispatcher(tmp_path, small_map) as dispatcher:
        yield dispatcher


async def me_status(live: LiveDispatcher, bearer: str | None) -> tuple[int, str | None]:
    """(status, role) of ``GET /auth/me`` with a bearer: 401 once it is revoked."""
    async with httpx.AsyncClient(base_url=live.url) as http:
        r = await http.get("/api/v1/auth/me", headers={"Authorization": f"Bearer {bearer}"})
    return r.status_code, r.json().get("role") if r.status_code == 200 else None


async def until_refused(live: LiveDispatcher, bearer: str | None, timeout_s: float = 5.0) -> None:
    """The dashboard revokes without waiting for the answer: wait for the 401."""
    deadline = time.monotonic() + timeout_s
    while (await me_status(live, bearer))[0] != 401:
        if time.monotonic() > deadline:
            raise AssertionError(f"the bearer was still accepted after {timeout_s} s")
        await asyncio.sleep(0.05)


async def test_two_tabs_have_independent_sessions(live: LiveDispatcher) -> None:
    dashboard = Dashboard(live.url, port=free_port(), render_hz=30)
    async with serving(dashboard), browser_session(dashboard) as first:
        async with browser_session(dashboard) as second:
            assert first.controls is None and second.controls is None
            assert dashboard.view.link.state == "signed out"  # no credential: not live
            assert await sign_in(first, "alice") is None
            assert second.controls is None  # alice signing in gives the other tab nothing
            staff = first.controls
            assert staff is not None and set(staff.robot_panel.buttons) == {"estop", "pause"}
            assert "Signed in as <b>alice</b>" in first.sign_in.who.content
            await wait_for(lambda: dashboard.view.link.state == "live")  # read with alice's

            assert await sign_in(second, "root") is None
            admin = second.controls
            assert admin is not None
            assert set(admin.robot_panel.buttons) == {"estop", "pause", "resume", "release"}
            alice, root = first.session.bearer, second.session.bearer
            assert alice != root and await me_status(live, root) == (200, "admin")

            await asyncio.to_thread(first.sign_out)
            assert first.controls is None and second.controls is admin
            assert "Signed out." in first.sign_in.error.content
            await until_refused(live, alice)  # revoked at the dispatcher
            assert await me_status(live, root) == (200, "admin")
            await wait_for(lambda: dashboard.view.link.state == "live")  # now read with root's
        # the second tab closed: its person is signed out too
        await wait_for(lambda: len(dashboard.guis) == 1)
        await wait_for(lambda: dashboard.view.link.state == "signed out")
        await until_refused(live, root)


async def test_a_wrong_password_shows_why_and_gives_no_controls(live: LiveDispatcher) -> None:
    dashboard = Dashboard(live.url, port=free_port(), render_hz=30)
    async with serving(dashboard), browser_session(dashboard) as tab:
        assert await sign_in(tab, "alice", "not-alices-password") == "wrong username or password"
        assert tab.controls is None and tab.session.bearer is None
        assert "wrong username or password" in tab.sign_in.error.content
        assert tab.sign_in.password.value == ""  # the typed password does not linger
        assert await sign_in(tab, "alice", "") == "enter your username and password"


async def test_an_idle_tab_is_signed_out_and_its_bearer_revoked(live: LiveDispatcher) -> None:
    dashboard = Dashboard(live.url, port=free_port(), idle_timeout_s=1.0, render_hz=30)
    async with serving(dashboard), browser_session(dashboard) as tab:
        assert await sign_in(tab, "alice") is None
        bearer = tab.session.bearer
        started = time.monotonic()
        await wait_for(lambda: tab.controls is None, timeout_s=5.0)
        assert 1.0 <= time.monotonic() - started < 3.0
        assert "Signed out after 1 s without activity." in tab.sign_in.error.content
        await until_refused(live, bearer)


FLEET_CONTROLS = {"Request ride", "Cancel ride", "E-STOP", "Pause", "Resume", "Release e-stop"}


async def test_a_socket_from_another_origin_is_offered_only_the_sign_in(
    live: LiveDispatcher,
) -> None:
    """Probe finding 2: an anonymous viser WebSocket claiming Origin evil.example was
    offered every control. Now a connection carries no credential at all, whatever its
    origin, and gets the sign-in form only, even while someone else is signed in."""
    dashboard = Dashboard(live.url, port=free_port(), render_hz=30)
    async with serving(dashboard), browser_session(dashboard) as nurse:
        assert await sign_in(nurse, "root") is None  # an admin signed in on another tab
        assert dashboard.server is not None
        messages: list[dict[str, object]] = []
        async with connect(
            f"ws://127.0.0.1:{dashboard.server.get_port()}",
            subprotocols=[Subprotocol(f"viser-v{viser.__version__}")],
            origin=Origin("http://evil.example"),
            max_size=None,
        ) as ws:
            await ws.send(msgspec.msgpack.encode(CAMERA_REPORT))
            deadline = time.monotonic() + 2.0
            while time.monotonic() < deadline:
                with contextlib.suppress(TimeoutError):
                    frame = await asyncio.wait_for(ws.recv(), timeout=0.2)
                    if isinstance(frame, bytes):
                        messages += decode_frame(frame)[0]
        labels = set(gui_labels(messages).values())
        assert {"Sign in", "Username", "Password"} <= labels
        assert not labels & (FLEET_CONTROLS | {"Pickup", "Destination", "Robot"})
        assert nurse.controls is not None  # the admin's own tab kept its controls


async def test_a_bearer_the_dispatcher_refuses_ends_the_tabs_session(
    live: LiveDispatcher,
) -> None:
    dashboard = Dashboard(live.url, port=free_port(), render_hz=30)
    async with serving(dashboard), browser_session(dashboard) as tab:
        assert await sign_in(tab, "alice") is None
        controls = tab.controls
        assert controls is not None
        await wait_for(lambda: dashboard.view.map is not None)
        await wait_for(lambda: not controls.rides.request_button.disabled)
        async with httpx.AsyncClient(base_url=live.url) as http:  # revoked elsewhere
            auth = {"Authorization": f"Bearer {tab.session.bearer}"}
            assert (await http.post("/api/v1/auth/logout", headers=auth)).status_code == 204
        message = await asyncio.to_thread(controls.rides.submit_ride)
        assert message.startswith("ride refused: HTTP 401: ")
        await wait_for(lambda: tab.controls is None)  # on the next frame
        assert tab.session.bearer is None
        assert "The dispatcher no longer accepts your sign-in" in tab.sign_in.error.content
