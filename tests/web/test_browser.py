"""The dashboard in a real browser: Debian's headless Chromium (never a downloaded
one), the real dispatcher on loopback, parked agents on the real link.

Software WebGL takes most of 20 s to draw the first frame on a busy machine, so
the tests of this module share one dispatcher, dashboard and browser page.
Skipped when /usr/bin/chromium is missing (``.ci/run`` installs it).
"""

from __future__ import annotations

import asyncio
import contextlib
import io
import os
import time
from collections.abc import AsyncIterator, Awaitable, Callable
from pathlib import Path
from typing import Any

import cv2
import httpx
import numpy as np
import pytest
import pytest_asyncio

from protocol.hospital_map import parse_map
from tests.web.live_dispatcher import LiveDispatcher, free_port, live_dispatcher
from tests.web.maps import small_map_document
from web.app import Dashboard

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = [
    "--no-sandbox",
    "--use-gl=angle",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
]
ROBOTS = {"tow-01": (1.5, 2.0), "tow-02": (6.0, 5.0), "tow-03": (9.0, 5.0)}

pytestmark = [
    pytest.mark.skipif(not CHROMIUM.exists(), reason=f"{CHROMIUM} is not installed"),
    pytest.mark.asyncio(loop_scope="module"),
]


async def eventually(check: Callable[[], Awaitable[bool]], timeout_s: float = 45.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not await check():
        if time.monotonic() > deadline:
            raise AssertionError("condition not reached in time")
        await asyncio.sleep(0.2)


@pytest_asyncio.fixture(scope="module", loop_scope="module")
async def fleet(
    tmp_path_factory: pytest.TempPathFactory,
) -> AsyncIterator[tuple[LiveDispatcher, Dashboard]]:
    hospital = parse_map(small_map_document(), "small-map")
    folder = tmp_path_factory.mktemp("browser")
    async with live_dispatcher(folder, hospital, agents=tuple(ROBOTS)) as live:
        for robot_id, (x, y) in ROBOTS.items():
            await live.park(robot_id, x, y)
        dashboard = Dashboard(live.url, port=free_port(), staff_token=live.tokens["staff"])
        ready = asyncio.Event()
        with contextlib.redirect_stdout(io.StringIO()), contextlib.redirect_stderr(io.StringIO()):
            task = asyncio.create_task(dashboard.serve(ready))
            await ready.wait()
        try:
            yield live, dashboard
        finally:
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError):
                await task


@pytest_asyncio.fixture(scope="module", loop_scope="module")
async def page(fleet: tuple[LiveDispatcher, Dashboard]) -> AsyncIterator[Any]:
    from playwright.async_api import async_playwright

    _, dashboard = fleet
    async with async_playwright() as pw:
        browser = await pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            tab = await browser.new_page(viewport={"width": 1280, "height": 760})
            await tab.goto(dashboard.url)
            yield tab
        finally:
            await browser.close()


def canvas_stats(png: bytes) -> tuple[float, int]:
    """(grey-level standard deviation, distinct quantised colours) of a screenshot."""
    img = cv2.imdecode(np.frombuffer(png, dtype=np.uint8), cv2.IMREAD_COLOR)
    assert img is not None
    grey = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    quantised = (img // 32).reshape(-1, 3)
    return float(grey.std()), len(np.unique(quantised, axis=0))


async def test_the_scene_renders_and_the_fleet_table_lists_every_robot(
    fleet: tuple[LiveDispatcher, Dashboard], page: Any, tmp_path: Path
) -> None:
    await page.wait_for_selector('[data-robot-id="tow-03"]', timeout=60_000)
    listed = await page.locator("[data-robot-id]").evaluate_all(
        "rows => rows.map(r => r.dataset.robotId)"
    )
    assert sorted(listed) == sorted(ROBOTS)
    box = await page.locator("canvas").first.bounding_box()
    shot = tmp_path / "dashboard.png"

    async def scene_drawn() -> bool:
        # a clip of the page, not an element screenshot: those wait on a busy canvas
        png = await page.screenshot(clip=box, path=str(shot))
        std, colours = canvas_stats(png)
        return std > 12.0 and colours > 20  # a blank (or one-colour) canvas has neither

    await eventually(scene_drawn)
    if target := os.environ.get("TOWFLEET_SCREENSHOT"):  # for docs/img, on request
        await page.screenshot(path=target)


async def test_the_request_form_creates_a_ride_in_the_dispatcher(
    fleet: tuple[LiveDispatcher, Dashboard], page: Any
) -> None:
    live, _ = fleet
    await page.get_by_role("tab", name="Rides").click()
    await page.get_by_label("Destination").click()
    await page.get_by_role("option", name="Lab", exact=True).click()
    await page.get_by_label("Priority").click()
    await page.get_by_role("option", name="urgent").click()
    await page.get_by_role("button", name="Request ride").click()

    async def rides() -> list[dict[str, Any]]:
        async with httpx.AsyncClient(base_url=live.url) as http:
            r = await http.get(
                "/api/v1/rides", headers={"Authorization": f"Bearer {live.tokens['staff']}"}
            )
            return list(r.json()["items"])

    async def ride_stored() -> bool:
        return len(await rides()) == 1

    await eventually(ride_stored)
    (ride,) = await rides()
    assert (ride["pickup"], ride["destination"], ride["priority"]) == (
        "Ward A bed 1",
        "Lab",
        "urgent",
    )
    await page.get_by_text(f"ride {ride['id']} ").first.wait_for(
        timeout=10_000
    )  # the form's answer
