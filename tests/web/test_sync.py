"""FleetSync against a dispatcher on loopback: snapshot, events, and reconnecting by
itself when the dispatcher goes away and comes back."""

from __future__ import annotations

import asyncio
import contextlib
import time
from collections.abc import AsyncIterator, Callable, Iterator

import pytest

from tests.web.fake_dispatcher import STAFF, FakeDispatcher
from tests.web.maps import small_map_document
from web.client import Backoff, DispatcherClient, FleetSync
from web.fleet_view import FleetView


async def wait_for(predicate: Callable[[], bool], timeout_s: float = 10.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not predicate():
        if time.monotonic() > deadline:
            raise AssertionError("condition not reached in time")
        await asyncio.sleep(0.02)


@pytest.fixture
def dispatcher() -> Iterator[FakeDispatcher]:
    fake = FakeDispatcher(small_map_document())
    fake.add_robot("tow-01", 1.5, 2.0)
    fake.start()
    yield fake
    with contextlib.suppress(AssertionError):
        fake.stop()


@contextlib.asynccontextmanager
async def running_sync(url: str, token: str = STAFF) -> AsyncIterator[FleetSync]:
    client = DispatcherClient(url, token=token)
    sync = FleetSync(client, FleetView(), backoff=Backoff(initial_s=0.05, max_s=0.4, jitter=0.0))
    task = asyncio.create_task(sync.run())
    try:
        yield sync
    finally:
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task
        await client.aclose()


async def test_snapshot_then_events_reach_the_view(dispatcher: FakeDispatcher) -> None:
    async with running_sync(dispatcher.url) as sync:
        view = sync.view
        await wait_for(lambda: view.link.state == "live" and dispatcher.subscribers() == 1)
        assert view.map is not None and view.map.name == "web-test-floor"
        assert set(view.robots) == {"tow-01"}
        pose = {"x": 3.25, "y": 2.0, "yaw_rad": 0.5}
        await asyncio.to_thread(
            dispatcher.publish,
            "robot.telemetry",
            {"robot_id": "tow-01", "pose": pose, "cross_track_m": 0.02},
        )
        await wait_for(lambda: view.poses["tow-01"].x_m == 3.25)
        assert view.poses["tow-01"].yaw_rad == pytest.approx(0.5)
        assert len(view.cross_track["tow-01"]) == 1


async def test_reconnects_after_the_dispatcher_restarts(dispatcher: FakeDispatcher) -> None:
    async with running_sync(dispatcher.url) as sync:
        view = sync.view
        await wait_for(lambda: view.link.state == "live" and dispatcher.subscribers() == 1)
        assert sync.sessions == 1

        await asyncio.to_thread(dispatcher.stop)
        await wait_for(lambda: view.link.state == "reconnecting")
        await wait_for(lambda: view.link.attempts >= 2)  # it keeps trying while the server is down
        assert "reach" in view.link.detail or "closed" in view.link.detail

        dispatcher.add_robot("tow-02", 4.0, 2.0)  # the restarted dispatcher knows a new robot
        await asyncio.to_thread(dispatcher.start)
        await wait_for(lambda: view.link.state == "live" and sync.sessions == 2)
        assert set(view.robots) == {"tow-01", "tow-02"}
        assert view.link.attempts == 0

        # seq restarts at 1 after the restart: the new session must not drop it as stale
        await wait_for(lambda: dispatcher.subscribers() == 1)
        moved = {"robot_id": "tow-02", "pose": {"x": 5.0, "y": 2.0, "yaw_rad": 0.0}}
        await asyncio.to_thread(dispatcher.publish, "robot.telemetry", moved)
        await wait_for(lambda: view.poses["tow-02"].x_m == 5.0)


async def test_refused_token_is_reported_and_retried(dispatcher: FakeDispatcher) -> None:
    async with running_sync(dispatcher.url, token="wrong") as sync:
        await wait_for(lambda: sync.view.link.attempts >= 2)
        assert sync.view.link.state == "reconnecting"
        assert sync.sessions == 0
        assert sync.view.robots == {}
