"""FleetSync against the real dispatcher on loopback (SQLite in a tmp folder):
snapshot, events, and reconnecting by itself when the dispatcher restarts."""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import AsyncIterator, Callable
from pathlib import Path

import httpx
import pytest

from protocol.hospital_map import HospitalMap
from tests.web.live_dispatcher import LiveDispatcher, live_dispatcher
from web.client import Backoff, DispatcherClient, FleetSync
from web.fleet_view import FleetView


async def wait_for(predicate: Callable[[], bool], timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError("condition not reached in time")
        await asyncio.sleep(0.02)


@pytest.fixture
async def live(tmp_path: Path, small_map: HospitalMap) -> AsyncIterator[LiveDispatcher]:
    async with live_dispatcher(tmp_path, small_map, agents=("tow-01", "tow-02")) as dispatcher:
        yield dispatcher


@contextlib.asynccontextmanager
async def running_sync(url: str, token: str) -> AsyncIterator[FleetSync]:
    client = DispatcherClient(url, token=token)
    backoff = Backoff(initial_s=0.05, max_s=0.4, jitter=0.0)
    sync = FleetSync(client, FleetView(), backoff=backoff, snapshot_every_s=5.0)
    task = asyncio.create_task(sync.run())
    try:
        yield sync
    finally:
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task
        await client.aclose()


async def test_snapshot_then_events_reach_the_view(live: LiveDispatcher) -> None:
    agent = await live.park("tow-01", 1.5, 2.0)
    async with running_sync(live.url, live.tokens["staff"]) as sync:
        view = sync.view
        await wait_for(lambda: view.link.state == "live")
        assert view.map is not None and view.map.name == "web-test-floor"
        await wait_for(lambda: "tow-01" in view.poses)
        assert view.poses["tow-01"].x_m == pytest.approx(1.5)
        agent.x = 3.25  # the agent's next state frames carry the move
        await wait_for(lambda: view.poses["tow-01"].x_m == pytest.approx(3.25))
        await live.send_telemetry(
            "tow-01", waypoints=[(3.5, 2.0), (3.75, 2.0)], virtual_arc=[(4, 2), (4.2, 2.1)]
        )
        await wait_for(lambda: view.telemetry["tow-01"].waypoints == [(3.5, 2.0), (3.75, 2.0)])
        assert view.telemetry["tow-01"].arc == [(4.0, 2.0), (4.2, 2.1)]
        assert view.robots["tow-01"].connected


async def test_reconnects_after_the_dispatcher_restarts(live: LiveDispatcher) -> None:
    await live.park("tow-01", 1.5, 2.0)
    async with running_sync(live.url, live.tokens["staff"]) as sync:
        view = sync.view
        await wait_for(lambda: view.link.state == "live" and "tow-01" in view.robots)
        assert sync.sessions == 1

        await live.stop()
        await wait_for(lambda: view.link.state == "reconnecting")
        await wait_for(lambda: view.link.attempts >= 2)  # it keeps trying while the server is down
        assert "cannot reach the dispatcher" in view.link.detail

        await live.start()  # a new process on the same port and database
        await wait_for(lambda: view.link.state == "live" and sync.sessions == 2)
        assert view.link.attempts == 0
        assert "tow-01" in view.robots  # read back from the database

        # seq starts over in the new process: its first events must not be dropped as stale
        async with httpx.AsyncClient(base_url=live.url) as http:
            auth = {"Authorization": f"Bearer {live.tokens['admin']}"}
            r = await http.post(
                "/api/v1/robots", json={"id": "tow-07", "name": "Tow 7"}, headers=auth
            )
            assert r.status_code == 201, r.text
        await wait_for(lambda: "tow-07" in view.robots, timeout_s=3.0)  # before any snapshot is due
        assert view.robots["tow-07"].name == "Tow 7"


async def test_a_refused_token_is_reported_and_retried(live: LiveDispatcher) -> None:
    async with running_sync(live.url, "tft_000000000000_" + "x" * 43) as sync:
        await wait_for(lambda: sync.view.link.attempts >= 2)
        assert sync.view.link.state == "reconnecting"
        assert sync.view.link.detail.startswith("HTTP 401: ")
        assert sync.sessions == 0
        assert sync.view.robots == {}
