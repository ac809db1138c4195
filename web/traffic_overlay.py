"""Traffic on the floor: the resources each robot holds, and what waiting robots wait for.

Polls ``GET /api/v1/traffic`` about once a second and draws two scene nodes:
``/traffic/reservations`` (each held resource's outline in its robot's colour, a
little above the tapes) and ``/traffic/waits`` (the resource a robot waits for, in
red, thicker; a blocked resource the same). Hooked up with one line in
``web.app.Dashboard.serve``.
"""

from __future__ import annotations

import asyncio
import functools
import hashlib
import logging
from typing import TYPE_CHECKING, Any

import numpy as np

from web.client import DispatcherError
from web.overlays import FleetLayer

if TYPE_CHECKING:
    from web.app import Dashboard

log = logging.getLogger("towfleet.dashboard")
POLL_S = 1.0  # [s] between two reads of the traffic
LIFT_M = 0.02  # [m] above the floor, over the tapes
WAIT_RGB = (220, 30, 30)

Segments = tuple[np.ndarray, np.ndarray]  # (N, 2, 3) float32 points, (N, 2, 3) uint8 colours


def robot_rgb(robot_id: str) -> tuple[int, int, int]:
    """A steady colour per robot (the same in every session)."""
    h = hashlib.sha256(robot_id.encode()).digest()
    return 60 + h[0] % 160, 60 + h[1] % 160, 60 + h[2] % 160


def outline_segments(outline: list[list[float]], rgb: tuple[int, int, int]) -> Segments:
    pts = np.asarray(outline, np.float32).reshape(-1, 2)
    if len(pts) < 2:
        return np.zeros((0, 2, 3), np.float32), np.zeros((0, 2, 3), np.uint8)
    xyz = np.column_stack([pts, np.full(len(pts), LIFT_M, np.float32)])
    seg = np.stack([xyz[:-1], xyz[1:]], axis=1)
    return seg, np.broadcast_to(np.array(rgb, np.uint8), seg.shape).copy()


def traffic_parts(traffic: dict[str, Any]) -> tuple[dict[str, Segments], dict[str, Segments]]:
    """Per robot: its reservations' segments, and the segments of what it waits for."""
    outlines = {r["resource"]: r["outline"] for r in traffic.get("reservations", [])}
    held: dict[str, list[Segments]] = {}
    for r in traffic.get("reservations", []):
        held.setdefault(r["robot_id"], []).append(
            outline_segments(r["outline"], robot_rgb(r["robot_id"]))
        )
    waits: dict[str, list[Segments]] = {}
    for w in traffic.get("waits", []):
        outline = outlines.get(w["resource"])
        if outline is not None:
            waits.setdefault(w["robot_id"], []).append(outline_segments(outline, WAIT_RGB))
    return _joined(held), _joined(waits)


def _joined(parts: dict[str, list[Segments]]) -> dict[str, Segments]:
    return {
        rid: (np.concatenate([p[0] for p in ps]), np.concatenate([p[1] for p in ps]))
        for rid, ps in parts.items()
    }


class TrafficOverlay:
    def __init__(self, dashboard: Dashboard) -> None:
        self.dashboard = dashboard
        self._layers: tuple[FleetLayer, FleetLayer] | None = None

    async def run(self) -> None:
        """Poll and draw until cancelled; a dispatcher with traffic off draws nothing."""
        from web.app import FRAME_TIMEOUT_S, run_on_viser_loop

        client = self.dashboard.client
        while True:
            await asyncio.sleep(POLL_S)
            try:
                traffic = await client._request("GET", "/traffic", token=client.token)
            except DispatcherError as exc:
                log.debug("traffic not read: %s", exc)
                continue
            server = self.dashboard.server
            if server is None or not isinstance(traffic, dict):
                continue
            draw = functools.partial(self.draw, traffic)
            await asyncio.to_thread(run_on_viser_loop, server, draw, timeout_s=FRAME_TIMEOUT_S)

    def draw(self, traffic: dict[str, Any]) -> None:
        server = self.dashboard.server
        assert server is not None
        if self._layers is None:
            self._layers = (
                FleetLayer(server.scene, "/traffic/reservations", "segments", thickness=3.0),
                FleetLayer(server.scene, "/traffic/waits", "segments", thickness=6.0),
            )
        held, waits = traffic_parts(traffic)
        for layer, parts in zip(self._layers, (held, waits), strict=True):
            for rid in set(layer.parts) - set(parts):
                layer.drop(rid)
            for rid, (points, colors) in parts.items():
                layer.put(rid, points, colors)
            layer.flush()
