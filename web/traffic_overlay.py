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
from collections.abc import Callable
from typing import Any

import numpy as np
import viser

from web.client import DispatcherClient, DispatcherError
from web.overlays import FleetLayer

log = logging.getLogger("towfleet.dashboard")
POLL_S = 1.0  # [s] between two reads of the traffic
LIFT_M = 0.02  # [m] above the floor, over the tapes
WAIT_RGB = (220, 30, 30)
DRAW_TIMEOUT_S = 30.0  # [s] for viser's loop to run one drawing

OnViserLoop = Callable[..., object]  # web.app.run_on_viser_loop(server, frame, timeout_s=...)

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
    """``server``: the dashboard's viser server once started; ``on_loop``: how a drawing
    runs on viser's own loop (``web.app.run_on_viser_loop``)."""

    def __init__(
        self,
        client: DispatcherClient,
        server: Callable[[], viser.ViserServer | None],
        on_loop: OnViserLoop,
    ) -> None:
        self.client = client
        self.server = server
        self.on_loop = on_loop
        self._layers: tuple[FleetLayer, FleetLayer] | None = None

    async def run(self) -> None:
        """Poll and draw until cancelled; a dispatcher with traffic off draws nothing."""
        client = self.client
        while True:
            await asyncio.sleep(POLL_S)
            if client._http.is_closed:
                return  # the dashboard is shutting down
            try:
                traffic = await client._request("GET", "/traffic", token=client.read_token)
            except DispatcherError as exc:
                log.debug("traffic not read: %s", exc)
                continue
            server = self.server()
            if server is None or not isinstance(traffic, dict):
                continue
            draw = functools.partial(self.draw, server, traffic)
            await asyncio.to_thread(self.on_loop, server, draw, timeout_s=DRAW_TIMEOUT_S)

    def draw(self, server: viser.ViserServer, traffic: dict[str, Any]) -> None:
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
