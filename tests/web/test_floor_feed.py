"""A simulator's floor reaches the dashboard's view: published over HTTP, polled."""

from __future__ import annotations

import logging

import httpx
import pytest

from harness.fleet.floor_publisher import FloorPublisher
from protocol.floor_objects import FloorObject, FloorSnapshot
from web.fleet_view import FLOOR_STALE_S, FleetView
from web.floor_feed import FloorFeed

SNAPSHOT = FloorSnapshot(
    t_s=42.0,
    objects=[
        FloorObject(id="p-1", kind="person", x_m=4.0, y_m=2.0, radius_m=0.3, speed_mps=1.1),
        FloorObject(id="cart-1", kind="cart", x_m=9.0, y_m=2.0, length_m=0.9, width_m=0.54),
    ],
)


async def test_the_published_floor_is_read_into_the_view_and_goes_stale() -> None:
    publisher = FloorPublisher()
    try:
        view = FleetView()
        feed = FloorFeed(publisher.url, view, clock=lambda: 100.0)
        publisher.publish(SNAPSHOT)
        async with httpx.AsyncClient() as http:
            assert await feed.read_once(http)
        assert view.floor == SNAPSHOT and view.floor_at_s == 100.0
        assert view.fresh_floor(100.0 + FLOOR_STALE_S) == SNAPSHOT
        assert view.fresh_floor(100.0 + FLOOR_STALE_S + 0.1) is None  # the simulator went quiet
        async with httpx.AsyncClient() as http:
            other = await http.get(publisher.url.replace("/floor", "/people"))
        assert other.status_code == 404
    finally:
        publisher.close()


async def test_a_feed_that_fails_is_reported_once_and_keeps_the_last_floor(
    caplog: pytest.LogCaptureFixture,
) -> None:
    publisher = FloorPublisher()
    url = publisher.url
    view = FleetView()
    feed = FloorFeed(url, view, clock=lambda: 1.0)
    publisher.publish(SNAPSHOT)
    async with httpx.AsyncClient() as http:
        assert await feed.read_once(http)
        publisher.close()  # the simulator stopped
        caplog.set_level(logging.WARNING, logger="towfleet.dashboard")
        assert not await feed.read_once(http)
        assert not await feed.read_once(http)
    warnings = [r.getMessage() for r in caplog.records]
    assert len(warnings) == 1 and warnings[0].startswith(f"floor feed {url} not read: ")
    assert view.floor == SNAPSHOT


def test_a_feed_url_must_be_http() -> None:
    with pytest.raises(ValueError, match="floor_feed: 'sim:8090/floor' is not an http"):
        FloorFeed("sim:8090/floor", FleetView())
