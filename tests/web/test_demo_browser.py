"""``towfleet demo`` end to end, in a real browser: Debian's headless Chromium
(never a downloaded one) against the demo's dashboard, real agents on the link.

One demo serves the whole module (starting it and drawing the first WebGL frame in
software take most of the time); the last test stops it with Ctrl-C. The page
starts signed out, signs in as the demo's staff member (its password is in the
banner), then signs out and in again as its admin. Skipped when /usr/bin/chromium is
missing (``.ci/run`` installs it).
"""

from __future__ import annotations

import asyncio
import os
import signal
import sqlite3
import subprocess
import sys
from collections.abc import AsyncIterator, Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
import pytest_asyncio

from cli.bench.browser_pages import CHROMIUM, CHROMIUM_ARGS
from tests.web.demo_kit import (
    IMAGE_STATS_JS,
    PLOT_PIXELS_JS,
    Demo,
    canvas_stats,
    eventually,
    form_field,
    settle,
    sign_in_on,
)
from tests.web.live_dispatcher import free_port
from tests.web.viser_wire import SceneWire

ROBOTS = ("tow-01", "tow-02")
REPO = Path(__file__).resolve().parents[2]

pytestmark = [
    pytest.mark.browser,  # headless Chromium
    pytest.mark.skipif(not CHROMIUM.exists(), reason=f"{CHROMIUM} is not installed"),
    pytest.mark.asyncio(loop_scope="module"),
]


@pytest.fixture(scope="module")
def demo(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Demo]:
    folder = tmp_path_factory.mktemp("demo")
    api_port, dashboard_port = free_port(), free_port()
    args = ["--robots", str(len(ROBOTS)), "--data-dir", str(folder / "data"),
            "--api-port", str(api_port), "--dashboard-port", str(dashboard_port),
            "--camera-hz", "5"]  # fmt: skip
    with (folder / "demo.stderr").open("w") as err:
        process = subprocess.Popen(
            [sys.executable, "-m", "cli.main", "demo", *args],
            cwd=REPO,
            stdout=subprocess.PIPE,
            stderr=err,
            text=True,
        )
    try:
        yield Demo(process, folder, api_port, dashboard_port)
    finally:
        if process.poll() is None:
            process.send_signal(signal.SIGINT)
            process.wait(60)


@pytest.fixture(scope="module")
def wire() -> SceneWire:
    """The scene as the browser received it over viser's WebSocket."""
    return SceneWire()


@pytest_asyncio.fixture(scope="module", loop_scope="module")
async def page(demo: Demo, wire: SceneWire) -> AsyncIterator[Any]:
    """The dashboard in Chromium, opened as soon as it answers (before the robots
    have connected: drawing the first frame in software is the slow part)."""
    from playwright.async_api import async_playwright

    async def dashboard_up() -> bool:
        assert demo.process.poll() is None, demo.stderr_path.read_text()
        async with httpx.AsyncClient() as http:
            try:
                return (await http.get(demo.dashboard_url, timeout=2)).status_code == 200
            except httpx.HTTPError:
                return False

    await eventually(dashboard_up, timeout_s=120)
    async with async_playwright() as pw:
        browser = await pw.chromium.launch(executable_path=str(CHROMIUM), args=CHROMIUM_ARGS)
        try:
            tab = await browser.new_page(viewport={"width": 1024, "height": 640})
            tab.on("websocket", lambda ws: ws.on("framereceived", wire.feed))
            await tab.goto(demo.dashboard_url)
            yield tab
        finally:
            await browser.close()


async def buttons_named(page: Any, *names: str) -> dict[str, int]:
    """How many buttons of each name the page shows now."""
    return {n: await page.get_by_role("button", name=n, exact=True).count() for n in names}


FLEET_CONTROLS = ("Request ride", "Cancel ride", "E-STOP", "Pause", "Resume", "Release e-stop")


async def test_the_demo_prints_its_addresses_and_connects_every_robot(
    demo: Demo, page: Any
) -> None:
    banner = await asyncio.to_thread(demo.banner)  # meanwhile the page is loading
    assert any(line.split()[:2] == ["dashboard", demo.dashboard_url] for line in banner)
    assert any(line.split()[:2] == ["API", demo.api_url] for line in banner)
    assert demo.account("staff")[0] == "nurse" and demo.account("admin")[0] == "admin"
    assert len(demo.account("staff")[1]) >= 12  # a fresh random password each start
    async with httpx.AsyncClient(base_url=demo.api_url, headers=demo.auth()) as http:
        robots = (await http.get("/api/v1/robots")).json()
    assert sorted(r["id"] for r in robots) == list(ROBOTS)
    assert all(r["connected"] for r in robots)
    # robots wake up at the depot, then at the chargers: depot (45.5, 31.5), charger-1 (45.5, 21.5)
    poses = {r["id"]: (r["pose"]["x"], r["pose"]["y"]) for r in robots}
    assert poses["tow-01"] == pytest.approx((45.5, 31.5), abs=0.3)
    assert poses["tow-02"] == pytest.approx((45.5, 21.5), abs=0.3)


async def test_an_unsigned_page_shows_the_floor_and_nothing_that_changes_the_fleet(
    demo: Demo, page: Any, tmp_path: Path
) -> None:
    await page.get_by_role("button", name="Sign in").wait_for(timeout=90_000)
    box = await page.locator("canvas").first.bounding_box()

    async def scene_drawn() -> bool:
        # a clip of the page, not an element screenshot: those wait on a busy canvas
        png = await page.screenshot(clip=box, path=str(tmp_path / "scene.png"))
        std, colours = canvas_stats(png)
        return std > 12.0 and colours > 20  # a blank (or one-colour) canvas has neither

    await eventually(scene_drawn)  # the floor, read with the dashboard's viewer token
    assert await buttons_named(page, *FLEET_CONTROLS) == dict.fromkeys(FLEET_CONTROLS, 0)
    assert await page.get_by_role("tab", name="Rides").count() == 0
    assert await page.get_by_label("Pickup").count() == 0  # no ride form
    assert await page.locator("[data-robot-id], [data-ride-id]").count() == 0  # no tables


async def test_a_wrong_password_shows_an_error_and_no_controls(demo: Demo, page: Any) -> None:
    username, _ = demo.account("staff")
    await sign_in_on(page, username, "not-the-password")
    await page.get_by_text("wrong username or password").wait_for(timeout=15_000)
    assert await buttons_named(page, *FLEET_CONTROLS) == dict.fromkeys(FLEET_CONTROLS, 0)
    assert await form_field(page, "Password").input_value() == ""  # cleared, not kept
    masked = "e => getComputedStyle(e).webkitTextSecurity"
    assert await form_field(page, "Password").evaluate(masked) == "disc"  # typed as dots
    assert await form_field(page, "Username").evaluate(masked) == "none"


async def test_a_staff_member_signs_in_and_sees_the_fleet(demo: Demo, page: Any) -> None:
    await sign_in_on(page, *demo.account("staff"))
    await page.get_by_text("Signed in as nurse").wait_for(timeout=15_000)
    await page.wait_for_selector(f'[data-robot-id="{ROBOTS[-1]}"]', timeout=90_000)
    listed = await page.locator("[data-robot-id]").evaluate_all(
        "rows => rows.map(r => r.dataset.robotId)"
    )
    assert sorted(listed) == list(ROBOTS)
    await page.get_by_role("tab", name="Robot").click()
    # staff may stop a robot; restarting one is an admin's
    assert await buttons_named(page, "E-STOP", "Pause", "Resume", "Release e-stop") == {
        "E-STOP": 1,
        "Pause": 1,
        "Resume": 0,
        "Release e-stop": 0,
    }


async def test_the_request_form_creates_a_ride_in_the_dispatcher(demo: Demo, page: Any) -> None:
    await page.get_by_role("tab", name="Rides").click()
    await page.get_by_label("Pickup").click()
    await page.get_by_role("option", name="ward-a-1", exact=True).click()
    await settle(page)
    await page.get_by_label("Destination").click()
    await page.get_by_role("option", name="lab-1", exact=True).click()
    await settle(page)
    await page.get_by_label("Priority").click()
    await page.get_by_role("option", name="urgent").click()
    await settle(page)  # the priority reaches the dashboard before the click
    await page.get_by_role("button", name="Request ride").click()

    async def rides() -> list[dict[str, Any]]:
        async with httpx.AsyncClient(base_url=demo.api_url, headers=demo.auth()) as http:
            return list((await http.get("/api/v1/rides")).json()["items"])

    async def ride_stored() -> bool:
        return any(r["pickup"] == "ward-a-1" for r in await rides())

    await eventually(ride_stored)
    ride = next(r for r in await rides() if r["pickup"] == "ward-a-1")
    assert (ride["destination"], ride["priority"]) == ("lab-1", "urgent")
    await page.get_by_text(f"ride {ride['id'][:8]} ").first.wait_for(timeout=15_000)
    async with httpx.AsyncClient(base_url=demo.api_url, headers=demo.auth()) as http:
        events = (await http.get(f"/api/v1/rides/{ride['id']}")).json()["events"]
    assert events[0]["actor"] == "user:nurse"  # the person who clicked, not a token


async def test_the_robot_panel_and_the_scene_show_what_the_agent_follows(
    demo: Demo, page: Any, wire: SceneWire
) -> None:
    """The robot with the browser's ride drives along a lane: its panel shows the
    agent's camera thumbnail and lane mask, and the scene its overlays."""
    async with httpx.AsyncClient(base_url=demo.api_url, headers=demo.auth()) as http:

        async def assigned() -> str | None:
            items = (await http.get("/api/v1/rides")).json()["items"]
            return next((r["robot_id"] for r in items if r["pickup"] == "ward-a-1"), None)

        robot_id: str | None = None

        async def has_robot() -> bool:
            nonlocal robot_id
            robot_id = await assigned()
            return robot_id is not None

        await eventually(has_robot)
    assert robot_id in ROBOTS
    await page.get_by_role("tab", name="Robot").click()
    await page.get_by_label("Robot", exact=True).click()
    await page.get_by_role("option", name=robot_id, exact=True).click()
    await page.get_by_text("Camera: live").wait_for(timeout=30_000)
    images = page.locator('img[src^="blob:"]')
    camera, mask = await images.evaluate_all(IMAGE_STATS_JS)
    # the agent's bird's-eye view: 160 px wide and taller than the 160 x 120 placeholder
    assert camera["w"] == 160 and camera["h"] > 120, camera
    assert camera["std"] > 10 and camera["coloured"] > 0.005, camera  # tapes, not a blank
    assert mask["w"] == 160 and mask["std"] > 20, mask  # white tape on black

    async def plotted() -> bool:  # the cross-track series, drawn in its blue (#1f6feb)
        return bool(await page.locator(".uplot canvas").first.evaluate(PLOT_PIXELS_JS) > 150)

    await eventually(plotted, timeout_s=10)

    # the fleet's overlays are one node per kind; this robot's part of each is the
    # points near where the dispatcher reports it
    async def robot_xy() -> np.ndarray:
        async with httpx.AsyncClient(base_url=demo.api_url, headers=demo.auth()) as http:
            robots = (await http.get("/api/v1/robots")).json()
        pose = next(r["pose"] for r in robots if r["id"] == robot_id)
        return np.array([pose["x"], pose["y"]])

    def near(node: Any, xy: np.ndarray, radius_m: float) -> np.ndarray:
        """The node's 3-vectors within ``radius_m`` of ``xy`` (a segment counts by
        either end, or by its closest point when it passes by)."""
        if node is None or not node.visible or node.points == 0:
            return np.zeros((0, 3))
        pts = node.xyz
        if node.type == "LineSegmentsMessage":
            a, b = pts[0::2, :2], pts[1::2, :2]
            ab = b - a
            t = np.clip(((xy - a) * ab).sum(1) / np.maximum((ab * ab).sum(1), 1e-12), 0, 1)
            close = np.linalg.norm(a + t[:, None] * ab - xy, axis=1) < radius_m
            return pts.reshape(-1, 2, 3)[close].reshape(-1, 3)
        return pts[np.linalg.norm(pts[:, :2] - xy, axis=1) < radius_m]

    def overlays(xy: np.ndarray) -> dict[str, Any]:
        nodes = wire.under("/paths/")
        trail = [n for name, n in nodes.items() if name.startswith("/paths/trails/")]
        return {
            "waypoints": nodes.get("/paths/waypoints"),
            "mine": near(nodes.get("/paths/waypoints"), xy, 3.0),
            "legs": near(nodes.get("/paths/routes"), xy, 1.5),
            "trail": sum(len(near(n, xy, 1.5)) for n in trail),
        }

    seen: dict[str, Any] = {}

    async def drawn() -> bool:
        xy = await robot_xy()
        o = overlays(xy)
        wps = o["waypoints"]
        if wps is None or len(wps.rgb) != wps.points:  # colours still on their way
            return False
        mine = np.linalg.norm(wps.xyz[:, :2] - xy, axis=1) < 3.0
        seen.update(o, rgb=wps.rgb[mine].copy())
        return bool(len(o["mine"]) >= 3 and len(o["legs"]) and o["trail"])

    await eventually(drawn, timeout_s=20)
    o = seen
    assert o["waypoints"].type == "PointCloudMessage"
    assert np.all(o["rgb"] == (230, 0, 200))  # its waypoints in their colour, one per point
    assert wire.nodes["/paths/routes"].type == "LineSegmentsMessage" and len(o["legs"]) >= 2
    assert o["trail"] >= 2  # segments of where it has been, ending near where it is
    arc = wire.nodes["/paths/arcs"]  # drawn apart, as a line, whenever a corner is taken
    assert arc.type == "LineSegmentsMessage" and (not arc.visible or arc.points >= 2)
    if target := os.environ.get("TOWFLEET_SCREENSHOT"):  # docs/img, on request: panel open
        await asyncio.sleep(float(os.environ.get("TOWFLEET_SCREENSHOT_DELAY_S", "0")))
        await page.screenshot(path=target)


async def test_signing_out_drops_the_controls_and_an_admin_gets_the_admin_buttons(
    demo: Demo, page: Any
) -> None:
    await page.get_by_role("button", name="Sign out").click()
    await page.get_by_text("Signed out.").wait_for(timeout=15_000)
    assert await buttons_named(page, *FLEET_CONTROLS) == dict.fromkeys(FLEET_CONTROLS, 0)
    assert await page.locator("[data-robot-id], [data-ride-id]").count() == 0
    # the same workstation, the next person: an admin
    await sign_in_on(page, *demo.account("admin"))
    await page.get_by_text("Signed in as admin").wait_for(timeout=15_000)
    await page.get_by_role("tab", name="Robot").click()
    await page.get_by_role("button", name="Release e-stop").wait_for(timeout=15_000)
    assert await buttons_named(page, "E-STOP", "Pause", "Resume", "Release e-stop") == {
        "E-STOP": 1,
        "Pause": 1,
        "Resume": 1,
        "Release e-stop": 1,
    }


async def test_ctrl_c_stops_everything_and_leaves_the_database_consistent(demo: Demo) -> None:
    demo.process.send_signal(signal.SIGINT)
    assert demo.process.wait(60) == 0
    stderr = demo.stderr_path.read_text()
    assert "towfleet demo: stopping" in stderr and "stopped; the database is" in stderr
    assert (
        "Application shutdown complete" in (demo.data_dir / "logs" / "dispatcher.log").read_text()
    )
    with httpx.Client() as http:
        for url in (demo.api_url, demo.dashboard_url):
            with pytest.raises(httpx.ConnectError):
                http.get(url, timeout=2)
    db = sqlite3.connect(demo.data_dir / "towfleet.db")
    try:
        assert db.execute("PRAGMA integrity_check").fetchone() == ("ok",)
        stored = db.execute("SELECT pickup, destination FROM rides").fetchall()
        robots = db.execute("SELECT id, status, ride_id FROM robots").fetchall()
        open_rides = db.execute(
            "SELECT id, robot_id FROM rides WHERE robot_id IS NOT NULL"
            " AND status NOT IN ('completed', 'cancelled', 'failed')"
        ).fetchall()
    finally:
        db.close()
    assert ("ward-a-1", "lab-1") in stored  # the ride the browser requested survived
    # every agent said goodbye, and robots and their open rides still point at each other
    assert sorted((rid, status) for rid, status, _ in robots) == [(r, "offline") for r in ROBOTS]
    assert {ride_id: robot for ride_id, robot in open_rides} == {
        ride: rid for rid, _, ride in robots if ride is not None
    }
