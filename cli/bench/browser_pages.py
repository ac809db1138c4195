"""What real browsers see of a busy dashboard: N headless Chromium pages on one
viser server, each counting in the page the scene updates (WebSocket messages)
it receives and the animation frames (``requestAnimationFrame``) it draws.

Used by ``towfleet bench dashboard --browsers N``. Chromium is the system's
(``/usr/bin/chromium`` by default, software WebGL), driven by Playwright; no
browser is downloaded.
"""

from __future__ import annotations

import asyncio
import statistics
import time
from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from protocol.errors import TowFleetError

CHROMIUM = Path("/usr/bin/chromium")
CHROMIUM_ARGS = (
    "--no-sandbox",
    "--use-gl=angle",
    "--use-angle=swiftshader",
    "--enable-unsafe-swiftshader",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--no-first-run",
)
VIEWPORT = {"width": 960, "height": 600}
# Runs before the page's own scripts: counts the animation frames the page draws.
# (viser's WebSocket lives in a Web Worker, out of reach of a page script; its
# frames are counted from Chromium's network events instead, ``_WireCounter``.)
COUNTERS_JS = """
window.__towfleet_frames = 0;
(() => {
  const tick = () => { window.__towfleet_frames += 1; requestAnimationFrame(tick); };
  requestAnimationFrame(tick);
})();
"""
READ_JS = "() => ({frames: window.__towfleet_frames, t_ms: performance.now()})"


class _WireCounter:
    """The viser messages one page's WebSocket received (Chromium's own count)."""

    def __init__(self, page: Any) -> None:
        self.messages = 0
        self.bytes = 0
        page.on("websocket", self._watch)

    def _watch(self, ws: Any) -> None:
        ws.on("framereceived", self._frame)

    def _frame(self, payload: bytes | str) -> None:
        self.messages += 1
        self.bytes += len(payload)


async def _read(page: Any, wire: _WireCounter) -> dict[str, Any]:
    drawn = await page.evaluate(READ_JS)
    return {**drawn, "messages": wire.messages, "bytes": wire.bytes, "wall_s": time.monotonic()}


class BrowserBenchError(TowFleetError, RuntimeError):
    """Chromium or Playwright is missing, or a page never drew its scene."""


@dataclass(frozen=True, slots=True)
class PageRates:
    """One page over the measured window."""

    scene_updates_per_s: float  # WebSocket messages from viser (one per flushed batch)
    animation_fps: float  # requestAnimationFrame callbacks: frames the page drew
    kbytes_per_s: float


def _rates(first: dict[str, Any], last: dict[str, Any]) -> PageRates:
    """Frames over the page's clock, messages over the wall clock they were counted on."""
    page_s = max(1e-3, (last["t_ms"] - first["t_ms"]) / 1000.0)
    wall_s = max(1e-3, last["wall_s"] - first["wall_s"])
    return PageRates(
        scene_updates_per_s=round((last["messages"] - first["messages"]) / wall_s, 2),
        animation_fps=round((last["frames"] - first["frames"]) / page_s, 2),
        kbytes_per_s=round((last["bytes"] - first["bytes"]) / wall_s / 1000.0, 1),
    )


async def _drawing(page: Any, wire: _WireCounter, *, timeout_s: float) -> None:
    """Wait until the page draws frames (the first software WebGL frame is slow)."""
    deadline = time.monotonic() + timeout_s
    before = await _read(page, wire)
    while True:
        await asyncio.sleep(1.0)
        now = await _read(page, wire)
        if now["frames"] - before["frames"] >= 2 and now["messages"] > 0:
            return
        if time.monotonic() > deadline:
            raise BrowserBenchError(f"a page drew no frame in {timeout_s:.0f} s")
        before = now


async def measure_pages(
    url: str,
    *,
    browsers: int,
    seconds: float,
    chromium: Path = CHROMIUM,
    warmup_timeout_s: float = 180.0,
) -> list[PageRates]:
    """Open ``browsers`` pages on ``url`` (one Chromium, one context each: separate
    sessions) and measure each over the same ``seconds`` once all of them draw."""
    if not chromium.exists():
        raise BrowserBenchError(f"--chromium: {chromium} does not exist (apt install chromium)")
    try:
        from playwright.async_api import async_playwright  # a dev dependency: only here
    except ImportError:
        raise BrowserBenchError(
            "--browsers needs Playwright: pip install -e '.[dev]' (no browser download)"
        ) from None
    async with async_playwright() as pw:
        browser = await pw.chromium.launch(executable_path=str(chromium), args=CHROMIUM_ARGS)
        try:
            pages = []
            for _ in range(browsers):
                context = await browser.new_context(viewport=VIEWPORT)  # type: ignore[arg-type]
                page = await context.new_page()
                await page.add_init_script(COUNTERS_JS)
                wire = _WireCounter(page)
                await page.goto(url)
                pages.append((page, wire))
            await asyncio.gather(*(_drawing(p, w, timeout_s=warmup_timeout_s) for p, w in pages))
            first = await asyncio.gather(*(_read(p, w) for p, w in pages))
            await asyncio.sleep(seconds)
            last = await asyncio.gather(*(_read(p, w) for p, w in pages))
        finally:
            await browser.close()
    return [_rates(a, b) for a, b in zip(first, last, strict=True)]


def _median(values: Iterable[float]) -> float:
    return round(statistics.median(values), 2)


def summarise(rates: list[PageRates]) -> dict[str, Any]:
    """Medians over the pages, and each page's figures."""
    return {
        "browsers": len(rates),
        "browser_scene_updates_per_s_median": _median(r.scene_updates_per_s for r in rates),
        "browser_animation_fps_median": _median(r.animation_fps for r in rates),
        "browser_kbytes_per_s_median": _median(r.kbytes_per_s for r in rates),
        "pages": [
            {"scene_updates_per_s": r.scene_updates_per_s, "animation_fps": r.animation_fps}
            for r in rates
        ],
    }
