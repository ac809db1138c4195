"""The whole dashboard process against a dispatcher on loopback, and its command line."""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import io
from collections.abc import AsyncIterator
from pathlib import Path
from typing import Any

import httpx
import pytest

from cli.bench.viser_probe import ViserProbe
from cli.commands.dashboard import check_args, configure
from cli.errors import CliError
from protocol.hospital_map import HospitalMap
from tests.web.live_dispatcher import ACCOUNTS, LiveDispatcher, free_port, live_dispatcher
from tests.web.test_sync import wait_for
from web.app import Dashboard
from web.gui import ClientGui, FleetGui


@pytest.fixture
async def live(tmp_path: Path, small_map: HospitalMap) -> AsyncIterator[LiveDispatcher]:
    async with live_dispatcher(tmp_path, small_map, agents=("tow-01", "tow-02")) as dispatcher:
        yield dispatcher


@contextlib.asynccontextmanager
async def serving(dashboard: Dashboard) -> AsyncIterator[Dashboard]:
    ready = asyncio.Event()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        task = asyncio.create_task(dashboard.serve(ready))
        waiter = asyncio.create_task(ready.wait())
        # a dashboard that dies while starting (its port taken) fails here, never hangs
        done, _ = await asyncio.wait({task, waiter}, timeout=60, return_when="FIRST_COMPLETED")
        if task in done:
            task.result()
        if waiter not in done:
            waiter.cancel()
            task.cancel()
            raise AssertionError("the dashboard did not start within 60 s")
    try:
        yield dashboard
    finally:
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task


@contextlib.asynccontextmanager
async def browser_session(dashboard: Dashboard) -> AsyncIterator[ClientGui]:
    """A viser client connects, as a browser tab would; yields its panel (signed out)."""
    assert dashboard.server is not None
    before = set(dashboard.guis)
    probe = ViserProbe(dashboard.server.get_port())
    await asyncio.to_thread(probe.__enter__)
    try:
        await wait_for(lambda: len(set(dashboard.guis) - before) == 1)
        (client_id,) = set(dashboard.guis) - before
        yield dashboard.guis[client_id]
    finally:
        await asyncio.to_thread(probe.__exit__)


async def sign_in(gui: ClientGui, username: str, password: str | None = None) -> str | None:
    """Type into the tab's sign-in form and press the button (on a worker thread,
    as viser runs the click); returns the form's error, None once signed in."""
    gui.sign_in.username.value = username  # type: ignore[misc]  # viser's setter
    gui.sign_in.password.value = (  # type: ignore[misc]
        ACCOUNTS[username][1] if password is None else password
    )
    return await asyncio.to_thread(gui.sign_in.attempt)


def controls_of(gui: ClientGui) -> FleetGui:
    assert gui.controls is not None, "the tab is not signed in"
    return gui.controls


async def rides_of(live: LiveDispatcher) -> list[dict[str, Any]]:
    async with httpx.AsyncClient(base_url=live.url) as http:
        auth = {"Authorization": f"Bearer {live.tokens['staff']}"}
        r = await http.get("/api/v1/rides", headers=auth)
        assert r.status_code == 200, r.text
        return list(r.json()["items"])


async def ride_actors(live: LiveDispatcher, ride_id: str) -> set[str]:
    async with httpx.AsyncClient(base_url=live.url) as http:
        auth = {"Authorization": f"Bearer {live.tokens['staff']}"}
        r = await http.get(f"/api/v1/rides/{ride_id}", headers=auth)
        assert r.status_code == 200, r.text
        return {e["actor"] for e in r.json()["events"]}


@pytest.mark.slow
async def test_dashboard_shows_the_fleet_and_requests_rides(live: LiveDispatcher) -> None:
    await live.park("tow-01", 1.5, 2.0)
    tow_02 = await live.park("tow-02", 9.0, 5.0)
    dashboard = Dashboard(live.url, port=free_port(), render_hz=30)
    # a deadline of its own: CI once saw this test hang for 300 s (pytest-timeout) with every
    # thread idle; a TimeoutError here names the await that waits
    async with asyncio.timeout(120), serving(dashboard), browser_session(dashboard) as tab:
        scene = dashboard.scene
        assert scene is not None
        assert await sign_in(tab, "alice") is None
        gui = controls_of(tab)
        # the first scene needs the dashboard's subscription and one render: on a two-core
        # machine running other suites that took over 10 s once, so the start gets 30
        await wait_for(lambda: set(scene.avatars) == {"tow-01", "tow-02"}, timeout_s=30.0)
        await wait_for(lambda: "/map/floor" in scene.map_nodes)
        await wait_for(lambda: "tow-02" in gui.fleet_table.content)
        assert gui.rides.pickup.value == "Ward A bed 1"
        # the dispatcher's route preview for the chosen stations, drawn for this session
        await wait_for(lambda: "Route: " in gui.rides.route_info.content)
        assert "0 lane changes: blue" in gui.rides.route_info.content

        # the form is submitted from a viser worker thread, as a browser click would be
        message = await asyncio.to_thread(gui.rides.submit_ride)
        (ride,) = await rides_of(live)
        assert message.startswith(f"ride {ride['id'][:8]} ")
        assert (ride["pickup"], ride["destination"]) == ("Ward A bed 1", "Radiology")
        assert "user:alice" in await ride_actors(live, ride["id"])  # the person, not a token
        await wait_for(lambda: f'data-ride-id="{ride["id"]}"' in gui.rides_table.content)

        gui.rides.destination.value = "Ward A bed 1"  # type: ignore[misc]  # viser's setter
        refused = await asyncio.to_thread(gui.rides.submit_ride)
        assert (
            refused
            == "ride refused: HTTP 422: destination: destination is the same station as pickup"
        )
        assert len(await rides_of(live)) == 1

        # staff may stop a robot: the dispatcher relays the e-stop to the agent
        gui.robot_panel.select("tow-02")
        assert (
            await asyncio.to_thread(gui.robot_panel.run_action, "estop") == "estop sent to tow-02"
        )
        await wait_for(lambda: "estop" in tow_02.actions)
        await wait_for(lambda: dashboard.view.robots["tow-02"].status == "estopped")
        # a staff member has no release button, and the dispatcher refuses it anyway
        assert set(gui.robot_panel.buttons) == {"estop", "pause"}
        released = await asyncio.to_thread(gui.robot_panel.run_action, "release")
        assert released.startswith("release tow-02 refused: HTTP 403: this needs the admin role")


@pytest.mark.slow
async def test_rides_can_be_cancelled_from_the_dashboard(live: LiveDispatcher) -> None:
    dashboard = Dashboard(live.url, port=free_port(), render_hz=30)
    async with serving(dashboard), browser_session(dashboard) as tab:
        assert await sign_in(tab, "alice") is None
        gui = controls_of(tab)
        await wait_for(
            lambda: dashboard.view.link.state == "live" and dashboard.view.map is not None
        )
        await wait_for(lambda: not gui.rides.request_button.disabled)
        await asyncio.to_thread(gui.rides.submit_ride)  # no robot: the ride stays queued
        await wait_for(lambda: not gui.rides.cancel_button.disabled)
        message = await asyncio.to_thread(gui.rides.cancel_selected)
        (ride,) = await rides_of(live)
        assert message == f"ride {ride['id'][:8]} cancelled"
        assert ride["status"] == "cancelled"


async def test_dashboard_keeps_serving_while_the_dispatcher_is_down(
    tmp_path: Path, small_map: HospitalMap
) -> None:
    live = LiveDispatcher(tmp_path, small_map, agents=("tow-09",))
    await live.make_tokens()  # the database exists; nothing listens on live.port yet
    dashboard = Dashboard(
        live.url, port=free_port(), viewer_token=live.tokens["viewer"], render_hz=30
    )
    async with serving(dashboard), browser_session(dashboard) as tab:
        scene = dashboard.scene
        assert scene is not None
        await wait_for(lambda: dashboard.view.link.attempts >= 1)
        await wait_for(lambda: "reconnecting" in tab.summary.content)
        frames = dashboard.frames
        await wait_for(lambda: dashboard.frames > frames)  # the render loop runs on
        refused = await sign_in(tab, "alice")
        assert refused is not None and refused.startswith(
            f"cannot sign in: cannot reach the dispatcher at {live.url}"
        )
        assert tab.controls is None

        await live.start()
        try:
            await live.park("tow-09", 2.0, 2.0)
            # the viewer token shows the floor to a tab nobody signed in on
            await wait_for(lambda: "tow-09" in scene.avatars, timeout_s=15)
            assert dashboard.view.link.state == "live"
            assert "/map/floor" in scene.map_nodes
            assert tab.controls is None
        finally:
            await live.close()


async def test_a_staff_token_given_as_the_viewer_token_is_not_used(
    live: LiveDispatcher, caplog: pytest.LogCaptureFixture
) -> None:
    dashboard = Dashboard(
        live.url, port=free_port(), viewer_token=live.tokens["staff"], render_hz=30
    )
    async with serving(dashboard):
        await wait_for(lambda: dashboard.viewer_token is None)
        await wait_for(lambda: dashboard.view.link.state == "signed out")
    (record,) = [r for r in caplog.records if "viewer token" in r.getMessage()]
    assert record.getMessage() == (
        "dashboard: the viewer token is a staff token, not a viewer token; not using it "
        "(create one with: towfleet tokens create --role viewer)"
    )


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    configure(parser)
    return parser.parse_args(list(argv))


def test_command_reads_flags_and_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("TOWFLEET_API_URL", "http://fleet:9000/")
    monkeypatch.setenv("TOWFLEET_DASHBOARD_PORT", "8181")
    monkeypatch.setenv("TOWFLEET_DASHBOARD_IDLE_TIMEOUT_S", "300")
    assert check_args(_args()) == ("http://fleet:9000", 8181, 300.0)
    assert check_args(_args("--port", "9999", "--api-url", "https://x")) == (
        "https://x",
        9999,
        300.0,
    )
    monkeypatch.delenv("TOWFLEET_DASHBOARD_IDLE_TIMEOUT_S")
    assert check_args(_args())[2] == 900.0  # 15 min
    assert check_args(_args("--idle-timeout-s", "60"))[2] == 60.0


def test_command_errors_name_the_flag(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("TOWFLEET_API_URL", "TOWFLEET_DASHBOARD_PORT"):
        monkeypatch.delenv(name, raising=False)
    with pytest.raises(
        CliError, match="--api-url must look like http://host:port, got 'localhost:8000'"
    ):
        check_args(_args("--api-url", "localhost:8000"))
    with pytest.raises(CliError, match=r"--port must be 1\.\.65535, got 70000"):
        check_args(_args("--port", "70000"))
    with pytest.raises(CliError, match="--idle-timeout-s must be a positive number"):
        check_args(_args("--idle-timeout-s", "0"))
    with pytest.raises(
        CliError, match="--floor-feed must look like http://host:port/floor, got 'sim:8090'"
    ):
        check_args(_args("--floor-feed", "sim:8090"))
    # the dashboard holds no staff or admin token any more, and says so
    with pytest.raises(CliError, match="--token: the dashboard no longer holds a token"):
        check_args(_args("--token", "t"))
    with pytest.raises(CliError, match="--admin-token: the dashboard no longer holds a token"):
        check_args(_args("--admin-token", "t"))
    monkeypatch.setenv("TOWFLEET_DASHBOARD_PORT", "eighty")
    with pytest.raises(CliError, match="TOWFLEET_DASHBOARD_PORT='eighty' is not a port number"):
        check_args(_args())


async def test_a_failing_frame_is_logged_once_and_rendering_goes_on(
    live: LiveDispatcher, caplog: pytest.LogCaptureFixture
) -> None:
    dashboard = Dashboard(live.url, port=free_port(), render_hz=30)
    async with serving(dashboard):
        scene = dashboard.scene
        assert scene is not None

        def broken_sync(*args: object, **kwargs: object) -> None:
            raise RuntimeError("scene exploded")

        scene.sync = broken_sync  # type: ignore[method-assign]
        frames = dashboard.frames
        await wait_for(lambda: dashboard.frames > frames + 5)
    failures = [r for r in caplog.records if r.getMessage() == "dashboard frame failed"]
    assert len(failures) == 1 and "scene exploded" in str(failures[0].exc_info[1])  # type: ignore[index]
