"""The whole dashboard process against a dispatcher on loopback, and its command line."""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import io
from collections.abc import AsyncIterator, Iterator

import pytest

from cli.errors import CliError
from tests.web.fake_dispatcher import ADMIN, STAFF, FakeDispatcher, free_port
from tests.web.maps import small_map_document
from tests.web.test_sync import wait_for
from web.app import Dashboard
from web.commands.dashboard import check_args, configure


@pytest.fixture
def dispatcher() -> Iterator[FakeDispatcher]:
    fake = FakeDispatcher(small_map_document())
    fake.add_robot("tow-01", 1.5, 2.0)
    fake.add_robot("tow-02", 3.0, 5.0)
    fake.start()
    yield fake
    fake.stop()


@contextlib.asynccontextmanager
async def serving(dashboard: Dashboard) -> AsyncIterator[Dashboard]:
    ready = asyncio.Event()
    with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
        task = asyncio.create_task(dashboard.serve(ready))
        await ready.wait()
    try:
        yield dashboard
    finally:
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task


async def test_dashboard_shows_the_fleet_and_requests_rides(dispatcher: FakeDispatcher) -> None:
    dashboard = Dashboard(
        dispatcher.url, port=free_port(), staff_token=STAFF, admin_token=ADMIN, render_hz=30
    )
    async with serving(dashboard):
        scene, gui = dashboard.scene, dashboard.gui
        assert scene is not None and gui is not None
        await wait_for(lambda: set(scene.avatars) == {"tow-01", "tow-02"})
        await wait_for(lambda: "/map/floor" in scene.map_nodes)
        await wait_for(lambda: "tow-02" in gui.fleet_table.content)
        assert gui.pickup.value == "Ward A bed 1"

        # the form is submitted from a viser worker thread, as a browser click would be
        message = await asyncio.to_thread(gui.submit_ride)
        (ride,) = dispatcher.rides.values()
        assert message.startswith(f"ride {ride['id'][:8]} queued")
        assert ride["pickup"] == "Ward A bed 1" and ride["destination"] == "Radiology"
        await wait_for(lambda: ride["id"][:8] in gui.rides_table.content)
        await wait_for(lambda: ride["id"] in scene.waiting)  # the chair waits at pickup

        gui.destination.value = "Ward A bed 1"  # type: ignore[misc]  # viser's setter
        refused = await asyncio.to_thread(gui.submit_ride)
        assert refused == "ride refused: HTTP 422: destination: must differ from pickup"
        assert len(dispatcher.rides) == 1

        panel = gui.robot_panel
        panel.select("tow-02")
        assert await asyncio.to_thread(panel.run_action, "pause") == "pause sent to tow-02"
        assert dispatcher.commands == [("tow-02", "pause")]


async def test_dashboard_keeps_serving_while_the_dispatcher_is_down() -> None:
    port = free_port()  # nothing listens here yet
    dashboard = Dashboard(
        f"http://127.0.0.1:{port}", port=free_port(), staff_token=STAFF, render_hz=30
    )
    async with serving(dashboard):
        await wait_for(lambda: dashboard.view.link.attempts >= 1)
        scene, gui = dashboard.scene, dashboard.gui
        assert scene is not None and gui is not None
        await wait_for(lambda: "reconnecting" in gui.summary.content)
        frames = dashboard.frames
        await asyncio.sleep(0.2)
        assert dashboard.frames > frames  # the render loop runs on
        message = await asyncio.to_thread(gui.submit_ride)
        assert message == "the map has no stations to ride between"

        late = FakeDispatcher(small_map_document(), port=port)
        late.add_robot("tow-09", 2.0, 2.0)
        await asyncio.to_thread(late.start)
        try:
            await wait_for(lambda: "tow-09" in scene.avatars, timeout_s=15)
            assert dashboard.view.link.state == "live"
        finally:
            await asyncio.to_thread(late.stop)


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
