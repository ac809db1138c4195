"""What the browser tests of ``towfleet demo`` share: the running demo and its
banner, waiting, signing in on the page, and the JavaScript that measures what the
page drew."""

from __future__ import annotations

import asyncio
import subprocess
import threading
import time
from collections.abc import Awaitable, Callable
from pathlib import Path
from typing import Any

import cv2
import numpy as np


class Demo:
    """A running ``towfleet demo``; its banner is read on a thread as it comes, so the
    browser can load the dashboard while the robots are still connecting."""

    def __init__(
        self, process: subprocess.Popen[str], folder: Path, api_port: int, dashboard_port: int
    ) -> None:
        self.process = process
        self.data_dir = folder / "data"
        self.stderr_path = folder / "demo.stderr"
        self.api_url = f"http://127.0.0.1:{api_port}"
        self.dashboard_url = f"http://127.0.0.1:{dashboard_port}"
        self._lines: list[str] = []
        self._banner_done = threading.Event()
        threading.Thread(target=self._read_banner, daemon=True).start()

    def _read_banner(self) -> None:
        assert self.process.stdout is not None
        for line in self.process.stdout:
            self._lines.append(line.rstrip("\n"))
            if line.startswith("Ctrl-C stops everything"):
                break
        self._banner_done.set()

    def banner(self, timeout_s: float = 150.0) -> list[str]:
        """stdout up to 'Ctrl-C stops everything.' (printed once every robot is connected)."""
        if not self._banner_done.wait(timeout_s):
            raise AssertionError(f"the demo printed no banner in {timeout_s:.0f} s: {self._lines}")
        return self._lines

    def auth(self) -> dict[str, str]:
        token = next(line.split()[-1] for line in self.banner() if "staff token" in line)
        return {"Authorization": f"Bearer {token}"}

    def account(self, role: str) -> tuple[str, str]:
        """(username, password) of the demo's account with ``role``, from its banner:
        ``  sign in      nurse / PASSWORD  (staff)``."""
        for line in self.banner():
            words = line.split()
            if words[:2] == ["sign", "in"] and words[-1] == f"({role})":
                return words[2], words[4]
        raise AssertionError(f"the banner names no {role} account: {self.banner()}")


async def eventually(check: Callable[[], Awaitable[bool]], timeout_s: float = 45.0) -> None:
    deadline = time.monotonic() + timeout_s
    while not await check():
        if time.monotonic() > deadline:
            raise AssertionError("condition not reached in time")
        await asyncio.sleep(0.25)


def canvas_stats(png: bytes) -> tuple[float, int]:
    """(grey-level standard deviation, distinct quantised colours) of a screenshot."""
    img = cv2.imdecode(np.frombuffer(png, dtype=np.uint8), cv2.IMREAD_COLOR)
    assert img is not None
    grey = cv2.cvtColor(img, cv2.COLOR_BGR2GRAY)
    return float(grey.std()), len(np.unique((img // 32).reshape(-1, 3), axis=0))


def form_field(page: Any, label: str) -> Any:
    """The input viser lays out beside ``label`` (its text inputs carry no id)."""
    return page.locator(f'label:text-is("{label}")').locator("xpath=ancestor::div[2]//input")


# viser 1.1.1's client sends every GUI message of a panel through one sender throttled
# to 50 ms that keeps only the latest message of a burst: a field's update followed
# within 50 ms by another field's update, a click or Enter is never sent (Playwright's
# fill then press loses the password in 19 of 20 sign-ins). A person's keystrokes and
# clicks are further apart; a test waits the window out with a timer in the page, which
# fires after the sender's own pending one, however slow the page is.
SETTLE_JS = "() => new Promise(done => setTimeout(done, 120))"


async def settle(page: Any) -> None:
    """Wait until the page's last GUI message has been sent to the dashboard."""
    await page.evaluate(SETTLE_JS)


async def sign_in_on(page: Any, username: str, password: str) -> None:
    """Type into the page's sign-in form and press Enter, as a person would."""
    await form_field(page, "Username").fill(username)
    await settle(page)
    await form_field(page, "Password").fill(password)
    await settle(page)
    await form_field(page, "Password").press("Enter")


# Draws each of the robot panel's images (camera, then lane mask) on a canvas: size,
# grey-level spread and the share of saturated pixels (tapes are coloured, the
# "no camera image" placeholder is grey).
IMAGE_STATS_JS = """
imgs => imgs.map(img => {
  const c = document.createElement("canvas");
  c.width = img.naturalWidth; c.height = img.naturalHeight;
  const g = c.getContext("2d"); g.drawImage(img, 0, 0);
  const d = g.getImageData(0, 0, c.width, c.height).data;
  let n = 0, sum = 0, sum2 = 0, coloured = 0;
  for (let i = 0; i < d.length; i += 4) {
    const y = (d[i] + d[i + 1] + d[i + 2]) / 3;
    sum += y; sum2 += y * y; n += 1;
    if (Math.max(d[i], d[i + 1], d[i + 2]) - Math.min(d[i], d[i + 1], d[i + 2]) > 60) coloured += 1;
  }
  const mean = sum / n;
  return {w: c.width, h: c.height, std: Math.sqrt(sum2 / n - mean * mean), coloured: coloured / n};
})
"""


# Pixels of the cross-track series' colour in the robot panel's uPlot canvas (a line
# across it: hundreds; the single point of an empty series: a dot of a few).
PLOT_PIXELS_JS = """
c => {
  const d = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
  let n = 0;
  for (let i = 0; i < d.length; i += 4) {
    if (Math.abs(d[i] - 31) < 40 && Math.abs(d[i + 1] - 111) < 40 && d[i + 2] > 190) n += 1;
  }
  return n;
}
"""
