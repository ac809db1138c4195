"""``towfleet bench dashboard``: scene and GUI refresh cost with N moving robots.

A synthetic fleet drives up and down the map's lanes (0.5 m/s, telemetry at 5 Hz
with waypoints, route and cross-track error, as the dispatcher relays it); each
frame runs the dashboard's real ``FleetScene.sync`` and ``FleetGui.refresh``
against a viser server. A loopback WebSocket client counts what one browser would
receive. Prints one JSON object: milliseconds per frame (median, p95, max), the
frame budget at the render rate, and bytes and messages per second to a browser.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import statistics
import sys
import time
from concurrent.futures import Future
from pathlib import Path
from typing import Any

import numpy as np
import viser

from cli.errors import CliError
from protocol.hospital_map import HospitalMap, MapError, load_map
from web.client import DispatcherError
from web.fleet_view import FleetView
from web.gui import FleetGui
from web.models import RideInfo, RideRequest, RobotAction, RoutePreview
from web.probe import ViserProbe
from web.scene import FleetScene

DEFAULT_MAP = Path(__file__).resolve().parents[2] / "maps" / "demo_hospital.yaml"
SPEED_MPS = 0.5  # [m/s] synthetic robots' speed along their lane
TELEMETRY_HZ = 5.0  # [Hz] what agents send through the dispatcher


class NoDispatcher:
    """The benchmark has no dispatcher; GUI actions (never clicked here) say so."""

    def create_ride(self, request: RideRequest) -> RideInfo:
        raise DispatcherError("benchmark: no dispatcher")

    def cancel_ride(self, ride_id: str) -> RideInfo:
        raise DispatcherError("benchmark: no dispatcher")

    def command_robot(self, robot_id: str, action: RobotAction) -> None:
        raise DispatcherError("benchmark: no dispatcher")

    def preview_route(self, pickup: str, destination: str) -> Future[RoutePreview]:
        future: Future[RoutePreview] = Future()
        future.set_exception(DispatcherError("benchmark: no dispatcher"))
        return future


def configure(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("--robots", type=int, default=20, help="fleet size (default %(default)s)")
    parser.add_argument(
        "--seconds", type=float, default=10.0, help="simulated time (default %(default)s)"
    )
    parser.add_argument("--hz", type=float, default=15.0, help="render rate (default %(default)s)")
    parser.add_argument("--map", type=Path, default=DEFAULT_MAP, help="hospital map file")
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


def run_bench(hmap: HospitalMap, *, robots: int, seconds: float, hz: float) -> dict[str, Any]:
    with contextlib.redirect_stdout(io.StringIO()):
        server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    try:
        view = FleetView()
        view.set_map(hmap)
        view.load_robots([], now_s=0.0)
        for k in range(robots):
            robot = {
                "id": f"bench-{k:02d}",
                "name": f"Bench {k}",
                "status": "busy",
                "connected": True,
            }
            view.apply_event({"type": "robot.updated", "data": robot}, now_s=0.0)
        scene = FleetScene(server)
        gui = FleetGui(server.gui, NoDispatcher(), is_admin=True)
        scene.build_map(hmap)
        gui.rides.set_map(hmap)
        return _frames(server, view, scene, gui, hmap, robots=robots, seconds=seconds, hz=hz)
    finally:
        with contextlib.redirect_stdout(sys.stderr):  # viser says goodbye on stdout
            server.stop()


def _frames(
    server: viser.ViserServer,
    view: FleetView,
    scene: FleetScene,
    gui: FleetGui,
    hmap: HospitalMap,
    *,
    robots: int,
    seconds: float,
    hz: float,
) -> dict[str, Any]:
    frames = max(1, round(seconds * hz))
    per_telemetry = max(1, round(hz / TELEMETRY_HZ))
    costs_ms: list[float] = []
    with ViserProbe(server.get_port()) as probe:
        time.sleep(0.5)  # the probe receives the initial scene first; counted apart
        start_bytes, start_msgs = probe.bytes, probe.messages
        wall0 = time.perf_counter()
        for f in range(frames):
            t_s = f / hz
            if f % per_telemetry == 0:
                for k in range(robots):
                    event = {"type": "robot.telemetry", "data": telemetry(hmap, k, t_s)}
                    view.apply_event(event, now_s=t_s)
            tick = time.perf_counter()
            scene.sync(view, now_s=t_s)
            gui.refresh(view, now_s=t_s)
            costs_ms.append(1000 * (time.perf_counter() - tick))
            if f % round(hz) == 0:
                print(f"bench dashboard: frame {f}/{frames}", file=sys.stderr)
            time.sleep(max(0.0, wall0 + (f + 1) / hz - time.perf_counter()))
        time.sleep(0.3)
        elapsed_s = time.perf_counter() - wall0
        live_bytes, live_msgs = probe.bytes - start_bytes, probe.messages - start_msgs
    costs = sorted(costs_ms)
    return {
        "bench": "dashboard",
        "robots": robots,
        "render_hz": hz,
        "frames": frames,
        "frame_ms_median": round(statistics.median(costs), 3),
        "frame_ms_p95": round(costs[int(0.95 * (len(costs) - 1))], 3),
        "frame_ms_max": round(costs[-1], 3),
        "frame_budget_used": round(statistics.median(costs) * hz / 1000, 4),
        "browser_initial_bytes": start_bytes,
        "browser_bytes_per_s": round(live_bytes / elapsed_s),
        "browser_frames_per_s": round(live_msgs / elapsed_s, 1),
    }


def run(args: argparse.Namespace) -> int:
    if args.robots < 1 or args.robots > 200:
        raise CliError(f"--robots must be 1..200, got {args.robots}")
    if args.hz <= 0 or args.seconds <= 0:
        raise CliError("--hz and --seconds must be positive")
    try:
        hmap = load_map(args.map)
    except MapError as exc:
        raise CliError(str(exc)) from None
    result = run_bench(hmap, robots=args.robots, seconds=args.seconds, hz=args.hz)
    print(json.dumps(result))
    return 0
