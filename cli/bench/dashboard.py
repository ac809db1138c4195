"""``towfleet bench dashboard``: scene and GUI refresh cost with N moving robots.

A synthetic fleet drives up and down the map's lanes (0.5 m/s, telemetry at 5 Hz
with waypoints, route and cross-track error, as the dispatcher relays it); each
frame runs the dashboard's real ``FleetScene.sync`` and ``FleetGui.refresh``
against a viser server. A loopback WebSocket client counts what one browser would
receive. Prints one JSON object: milliseconds per frame (median, p95, max: wall
clock, which includes every other thread and process the two cores run meanwhile),
the frame thread's own CPU milliseconds (median: what load does not inflate), the
1-minute load average, the frame budget at the render rate, and bytes and messages
per second to a browser.

``--browsers N`` opens N headless Chromium pages instead (``cli/bench/browser_pages.py``),
each with its own control panel as in the dashboard, and reports what the pages
counted themselves: scene updates received and animation frames drawn per second,
the median over the pages, and each page.
"""

from __future__ import annotations

import argparse
import asyncio
import contextlib
import functools
import io
import json
import math
import os
import statistics
import sys
import threading
import time
from collections.abc import Iterator
from concurrent.futures import Future
from pathlib import Path
from typing import Any

import numpy as np
import viser

from cli.bench.browser_pages import CHROMIUM, BrowserBenchError, measure_pages, summarise
from cli.bench.viser_probe import ViserProbe
from cli.errors import CliError
from cli.options import add_json, add_map
from protocol.hospital_map import HospitalMap, load_map
from web.app import FRAME_TIMEOUT_S, run_on_viser_loop
from web.client import DispatcherError
from web.fleet_view import FleetView
from web.gui import FleetGui, style_panel
from web.models import RideInfo, RideRequest, RobotAction, RoutePreview
from web.scene import FleetScene

SPEED_MPS = 0.5  # [m/s] synthetic robots' speed along their lane
TELEMETRY_HZ = 5.0  # [Hz] what agents send through the dispatcher


class NoDispatcher:
    """The benchmark has no dispatcher; GUI actions (never clicked here) say so."""

    def create_ride(self, request: RideRequest) -> RideInfo:
        raise DispatcherError("benchmark: no dispatcher")

    def cancel_ride(self, ride_id: str) -> RideInfo:
        raise DispatcherError("benchmark: no dispatcher")

    def retry_docking(self, ride_id: str) -> RideInfo:
        raise DispatcherError("benchmark: no dispatcher")

    def command_robot(self, robot_id: str, action: RobotAction) -> None:
        raise DispatcherError("benchmark: no dispatcher")

    def preview_route(self, pickup: str, destination: str) -> Future[RoutePreview]:
        future: Future[RoutePreview] = Future()
        future.set_exception(DispatcherError("benchmark: no dispatcher"))
        return future


def configure(parser: argparse.ArgumentParser) -> None:
    add_json(parser, what="the result (the default output)")
    parser.add_argument("--robots", type=int, default=20, help="fleet size (default %(default)s)")
    parser.add_argument(
        "--seconds", type=float, default=10.0, help="simulated time (default %(default)s)"
    )
    parser.add_argument("--hz", type=float, default=15.0, help="render rate (default %(default)s)")
    add_map(parser)
    parser.add_argument(
        "--browsers",
        type=int,
        default=0,
        metavar="N",
        help="measure in N headless Chromium pages instead of a loopback client (default 0)",
    )
    parser.add_argument(
        "--chromium",
        type=Path,
        default=CHROMIUM,
        metavar="PATH",
        help="the system's Chromium for --browsers (default %(default)s)",
    )
    parser.set_defaults(run=run)


def lane_position(line: np.ndarray, s_m: float) -> tuple[float, float, float]:
    """(x, y, heading) at arc length ``s_m`` on a sampled polyline, ping-ponging at the ends."""
    seg = np.linalg.norm(np.diff(line, axis=0), axis=1)
    cum = np.concatenate([[0.0], np.cumsum(seg)])
    length = float(cum[-1])
    phase = s_m % (2 * length)
    forward = phase <= length
    s = phase if forward else 2 * length - phase
    i = min(int(np.searchsorted(cum, s, side="right")) - 1, len(seg) - 1)
    t = (s - cum[i]) / max(seg[i], 1e-9)
    p = line[i] + t * (line[i + 1] - line[i])
    d = line[i + 1] - line[i]
    heading = math.atan2(d[1], d[0]) + (0.0 if forward else math.pi)
    return float(p[0]), float(p[1]), heading


def telemetry(hmap: HospitalMap, k: int, t_s: float) -> dict[str, Any]:
    lane = hmap.lanes[k % len(hmap.lanes)]
    line = lane.centreline
    s0 = 3.0 * k
    x, y, yaw = lane_position(line, s0 + SPEED_MPS * t_s)
    ahead = [lane_position(line, s0 + SPEED_MPS * t_s + 0.25 * j)[:2] for j in range(1, 7)]
    return {
        "robot_id": f"bench-{k:02d}",
        "pose": {"x": x, "y": y, "yaw_rad": yaw},
        "mode": "towing" if k % 2 else "standalone",
        "speed_mps": SPEED_MPS,
        "cross_track_m": 0.02 * math.sin(t_s + k),
        "waypoints": [list(p) for p in ahead],
        "route": [{"lane_id": lane.id, "color": lane.color, "points": line[::20].tolist()}],
        "wheelchair": {"docked": bool(k % 2), "model": "standard-18"},
    }


class SyntheticFleet:
    """The benchmark's fleet: telemetry into a ``FleetView``, then the dashboard's
    real ``FleetScene.sync`` and ``FleetGui.refresh`` (for each browser's panel)."""

    def __init__(self, server: viser.ViserServer, hmap: HospitalMap, *, robots: int, hz: float):
        self.server, self.hmap, self.robots, self.hz = server, hmap, robots, hz
        self.view = FleetView()
        self.view.set_map(hmap)
        self.view.load_robots([], now_s=0.0)
        for k in range(robots):
            robot = {
                "id": f"bench-{k:02d}",
                "name": f"Bench {k}",
                "status": "busy",
                "connected": True,
            }
            self.view.apply_event({"type": "robot.updated", "data": robot}, now_s=0.0)
        self.scene = FleetScene(server)
        self.scene.build_map(hmap)
        self.guis: list[FleetGui] = []
        self._lock = threading.Lock()
        self.costs_ms: list[float] = []  # wall clock: what a frame delays the next by
        self.cpu_ms: list[float] = []  # the frame's own thread's CPU: what load does not inflate
        self._per_telemetry = max(1, round(hz / TELEMETRY_HZ))

    def add_gui(self, gui: viser.GuiApi) -> None:
        """A control panel of its own, as the dashboard gives every browser."""
        style_panel(gui)  # as the dashboard styles every browser's panel
        panel = FleetGui(gui, NoDispatcher(), is_admin=True)
        panel.rides.set_map(self.hmap)
        with self._lock:
            self.guis.append(panel)

    def frame(self, f: int) -> None:
        t_s = f / self.hz
        if f % self._per_telemetry == 0:
            for k in range(self.robots):
                event = {"type": "robot.telemetry", "data": telemetry(self.hmap, k, t_s)}
                self.view.apply_event(event, now_s=t_s)
        tick, cpu_tick = time.perf_counter(), time.thread_time()
        self.scene.sync(self.view, now_s=t_s)
        with self._lock:
            guis = list(self.guis)
        for gui in guis:
            gui.refresh(self.view, now_s=t_s)
        self.costs_ms.append(1000 * (time.perf_counter() - tick))
        self.cpu_ms.append(1000 * (time.thread_time() - cpu_tick))

    def run_until(self, stop: threading.Event) -> None:
        """Frames at ``hz`` in real time until ``stop`` is set."""
        wall0, f = time.perf_counter(), 0
        while not stop.is_set():
            run_on_viser_loop(
                self.server, functools.partial(self.frame, f), timeout_s=FRAME_TIMEOUT_S
            )
            f += 1
            time.sleep(max(0.0, wall0 + f / self.hz - time.perf_counter()))

    def frame_figures(self) -> dict[str, Any]:
        costs = sorted(self.costs_ms)
        return {
            "bench": "dashboard",
            "robots": self.robots,
            "render_hz": self.hz,
            "frames": len(costs),
            "frame_ms_median": round(statistics.median(costs), 3),
            "frame_ms_p95": round(costs[int(0.95 * (len(costs) - 1))], 3),
            "frame_ms_max": round(costs[-1], 3),
            "frame_budget_used": round(statistics.median(costs) * self.hz / 1000, 4),
            "frame_cpu_ms_median": round(statistics.median(self.cpu_ms), 3),
            "load_average_1min": round(os.getloadavg()[0], 2),
        }


@contextlib.contextmanager
def _viser_server() -> Iterator[viser.ViserServer]:
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        yield server
    finally:
        with contextlib.redirect_stdout(sys.stderr):  # viser says goodbye on stdout
            server.stop()


def run_bench(hmap: HospitalMap, *, robots: int, seconds: float, hz: float) -> dict[str, Any]:
    """One loopback probe in the place of a browser: what it receives per second."""
    with _viser_server() as server:
        fleet = SyntheticFleet(server, hmap, robots=robots, hz=hz)
        fleet.add_gui(server.gui)
        frames = max(1, round(seconds * hz))
        with ViserProbe(server.get_port()) as probe:
            time.sleep(0.5)  # the probe receives the initial scene first; counted apart
            start_bytes, start_msgs = probe.bytes, probe.messages
            wall0 = time.perf_counter()
            for f in range(frames):
                run_on_viser_loop(
                    server, functools.partial(fleet.frame, f), timeout_s=FRAME_TIMEOUT_S
                )
                if f % round(hz) == 0:
                    print(f"bench dashboard: frame {f}/{frames}", file=sys.stderr)
                time.sleep(max(0.0, wall0 + (f + 1) / hz - time.perf_counter()))
            time.sleep(0.3)
            elapsed_s = time.perf_counter() - wall0
            live_bytes, live_msgs = probe.bytes - start_bytes, probe.messages - start_msgs
    return {
        **fleet.frame_figures(),
        "browser_initial_bytes": start_bytes,
        "browser_bytes_per_s": round(live_bytes / elapsed_s),
        "browser_frames_per_s": round(live_msgs / elapsed_s, 1),
    }


def run_browsers(
    hmap: HospitalMap, *, robots: int, seconds: float, hz: float, browsers: int, chromium: Path
) -> dict[str, Any]:
    """N headless Chromium pages on the moving fleet, each measured in the page."""
    with _viser_server() as server:
        fleet = SyntheticFleet(server, hmap, robots=robots, hz=hz)
        server.on_client_connect(lambda client: fleet.add_gui(client.gui))
        stop = threading.Event()
        driver = threading.Thread(target=fleet.run_until, args=(stop,), daemon=True)
        driver.start()
        try:
            print(f"bench dashboard: opening {browsers} Chromium pages", file=sys.stderr)
            url = f"http://127.0.0.1:{server.get_port()}"
            rates = asyncio.run(
                measure_pages(url, browsers=browsers, seconds=seconds, chromium=chromium)
            )
        except BrowserBenchError as exc:
            raise CliError(str(exc)) from None
        finally:
            stop.set()
            driver.join(5)
    return {**fleet.frame_figures(), **summarise(rates)}


def run(args: argparse.Namespace) -> int:
    if args.robots < 1 or args.robots > 200:
        raise CliError(f"--robots must be 1..200, got {args.robots}")
    if args.hz <= 0 or args.seconds <= 0:
        raise CliError("--hz and --seconds must be positive")
    if not 0 <= args.browsers <= 8:
        raise CliError(f"--browsers must be 0..8, got {args.browsers}")
    if args.browsers and not args.chromium.exists():
        raise CliError(f"--chromium: {args.chromium} does not exist (apt install chromium)")
    hmap = load_map(args.map)
    if args.browsers:
        result = run_browsers(
            hmap,
            robots=args.robots,
            seconds=args.seconds,
            hz=args.hz,
            browsers=args.browsers,
            chromium=args.chromium,
        )
    else:
        result = run_bench(hmap, robots=args.robots, seconds=args.seconds, hz=args.hz)
    print(json.dumps(result))
    return 0
