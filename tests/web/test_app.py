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
from tests.web.live_dispatcher import LiveDispatcher, free_port, live_dispatcher
from tests.web.test_sync import wait_for
from web.app import Dashboard
from web.gui import FleetGui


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
async def browser_session(dashboard: Dashboard) -> AsyncIterator[FleetGui]:
    """A viser client connects, as a browser tab would; yields its control panel."""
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


async def rides_of(live: LiveDispatcher) -> list[dict[str, Any]]:
    async with httpx.AsyncClient(base_url=live.url) as http:
        auth = {"Authorization": f"Bearer {live.tokens['staff']}"}
        r = await http.get("/api/v1/rides", headers=auth)
        assert r.status_code == 200, r.text
        return list(r.json()["items"])


@pytest.mark.slow
async def test_dashboard_shows_the_fleet_and_requests_rides(live: LiveDispatcher) -> None:
    await live.park("tow-01", 1.5, 2.0)
    tow_02 = await live.park("tow-02", 9.0, 5.0)
    dashboard = Dashboard(
        live.url, port=free_port(), staff_token=live.tokens["staff"], render_hz=30
    )
    # a deadline of its own: CI once saw this test hang for 300 s (pytest-timeout) with every
    # thread idle; a TimeoutError here names the await that waits
    async with asyncio.timeout(120), serving(dashboard), browser_session(dashboard) as gui:
        scene = dashboard.scene
        assert scene is not None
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
        assert message.startswith(f"ride {ride['id']} ")
        assert (ride["pickup"], ride["destination"]) == ("Ward A bed 1", "Radiology")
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
        # releasing it needs the admin token this dashboard was not given
        released = await asyncio.to_thread(gui.robot_panel.run_action, "release")
        assert released == "release tow-02 refused: release needs an admin token (--admin-token)"


@pytest.mark.slow
async def test_rides_can_be_cancelled_from_the_dashboard(live: LiveDispatcher) -> None:
    dashboard = Dashboard(
        live.url, port=free_port(), staff_token=live.tokens["staff"], render_hz=30
    )
    async with serving(dashboard), browser_session(dashboard) as gui:
        await wait_for(
            lambda: dashboard.view.link.state == "live" and dashboard.view.map is not None
        )
        await wait_for(lambda: not gui.rides.request_button.disabled)
        await asyncio.to_thread(gui.rides.submit_ride)  # no robot: the ride stays queued
        await wait_for(lambda: not gui.rides.cancel_button.disabled)
        message = await asyncio.to_thread(gui.rides.cancel_selected)
        (ride,) = await rides_of(live)
        assert message == f"ride {ride['id']} cancelled"
        assert ride["status"] == "cancelled"


async def test_dashboard_keeps_serving_while_the_dispatcher_is_down(
    tmp_path: Path, small_map: HospitalMap
) -> None:
    live = LiveDispatcher(tmp_path, small_map, agents=("tow-09",))
    await live.make_tokens()  # the database exists; nothing listens on live.port yet
    dashboard = Dashboard(
        live.url, port=free_port(), staff_token=live.tokens["staff"], render_hz=30
    )
    async with serving(dashboard), browser_session(dashboard) as gui:
        scene = dashboard.scene
        assert scene is not None
        await wait_for(lambda: dashboard.view.link.attempts >= 1)
        await wait_for(lambda: "reconnecting" in gui.summary.content)
        frames = dashboard.frames
        await wait_for(lambda: dashboard.frames > frames)  # the render loop runs on
        message = await asyncio.to_thread(gui.rides.submit_ride)
        assert message == "the map has no stations to ride between"

        await live.start()
        try:
            await live.park("tow-09", 2.0, 2.0)
            await wait_for(lambda: "tow-09" in scene.avatars, timeout_s=15)
            assert dashboard.view.link.state == "live"
            assert "/map/floor" in scene.map_nodes
        finally:
            await live.close()


@pytest.mark.slow
async def test_each_browser_has_its_own_control_panel(live: LiveDispatcher) -> None:
    dashboard = Dashboard(
        live.url, port=free_port(), staff_token=live.tokens["staff"], render_hz=30
    )
    async with serving(dashboard), browser_session(dashboard) as first:
        async with browser_session(dashboard) as second:
            assert first is not second and len(dashboard.guis) == 2
            await wait_for(lambda: second.rides.pickup.value == "Ward A bed 1")
            # a ride the direction-aware towing search can plan on this floor
            first.rides.pickup.value = "Lab"  # type: ignore[misc]  # viser's setter
            await asyncio.sleep(0.1)
            assert second.rides.pickup.value == "Ward A bed 1"  # not moved by the other nurse
            assert "0 active rides" in second.summary.content
            first.rides.destination.value = "Radiology"  # type: ignore[misc]
            message = await asyncio.to_thread(first.rides.submit_ride)
            assert "Lab → Radiology" in message
            # the ride shows in both tables: the fleet state is shared
            await wait_for(lambda: "1 active ride" in second.summary.content)
        await wait_for(lambda: len(dashboard.guis) == 1)  # the second tab closed


def _args(*argv: str) -> argparse.Namespace:
    parser = argparse.ArgumentParser()
    configure(parser)
    return parser.parse_args(list(argv))


def test_command_reads_flags_and_environment(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("TOWFLEET_API_URL", "http://fleet:9000/")
    monkeypatch.setenv("TOWFLEET_DASHBOARD_PORT", "8181")
    monkeypatch.setenv("TOWFLEET_STAFF_TOKEN", "t")
    assert check_args(_args()) == ("http://fleet:9000", 8181)
    assert check_args(_args("--port", "9999", "--api-url", "https://x")) == ("https://x", 9999)


def test_command_errors_name_the_flag(monkeypatch: pytest.MonkeyPatch) -> None:
    for name in ("TOWFLEET_API_URL", "TOWFLEET_DASHBOARD_PORT", "TOWFLEET_STAFF_TOKEN"):
        monkeypatch.delenv(name, raising=False)
    with pytest.raises(
        CliError, match="--api-url must look like http://host:port, got 'localhost:8000'"
    ):
        check_args(_args("--api-url", "localhost:8000", "--token", "t"))
    with pytest.raises(CliError, match=r"--port must be 1\.\.65535, got 70000"):
        check_args(_args("--port", "70000", "--token", "t"))
    with pytest.raises(CliError, match="pass --token or set TOWFLEET_STAFF_TOKEN"):
        check_args(_args())
    monkeypatch.setenv("TOWFLEET_DASHBOARD_PORT", "eighty")
    with pytest.raises(CliError, match="TOWFLEET_DASHBOARD_PORT='eighty' is not a port number"):
        check_args(_args("--token", "t"))


async def test_a_failing_frame_is_logged_once_and_rendering_goes_on(
    live: LiveDispatcher, caplog: pytest.LogCaptureFixture
) -> None:
    dashboard = Dashboard(
        live.url, port=free_port(), staff_token=live.tokens["staff"], render_hz=30
    )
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
