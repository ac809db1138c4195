"""People, parked beds and blocked robots on the dashboard's floor, read from the scene
wire a browser receives (tests/web/viser_wire.py), not from pixels."""

from __future__ import annotations

import asyncio
import contextlib
import math
import time
from datetime import UTC, datetime, timedelta

import msgspec
import numpy as np
import pytest
import viser
from websockets.asyncio.client import connect
from websockets.typing import Subprotocol

from cli.bench.viser_probe import CAMERA_REPORT
from protocol.floor_objects import FloorObject, FloorSnapshot
from tests.web.viser_wire import SceneWire
from web.fleet_view import FleetView
from web.floor_overlay import (
    BLOCKED_RGB,
    BLOCKED_RING_M,
    FLOOR_STALE_S,
    PERSON_RGB,
    box_edges,
)
from web.models import BlockedInfo, RobotInfo
from web.scene import FleetScene
from web.status import blocked_caption

SINCE = datetime(2026, 12, 22, 9, 30, 5, tzinfo=UTC)
FLOOR = FloorSnapshot(
    t_s=12.0,
    objects=[
        FloorObject(id="p-1", kind="person", x_m=4.0, y_m=2.0, radius_m=0.3, height_m=1.7),
        FloorObject(id="p-2", kind="person", x_m=6.5, y_m=3.0, radius_m=0.3, height_m=1.7),
        FloorObject(id="bed-1", kind="bed", x_m=9.0, y_m=2.0, length_m=2.1, width_m=0.96,
                    height_m=0.65),
    ],
)  # fmt: skip


def robot(robot_id: str, x: float, *, blocked: dict[str, object] | None = None) -> RobotInfo:
    return RobotInfo.model_validate(
        {"id": robot_id, "status": "busy", "pose": {"x": x, "y": 2.0, "yaw_rad": 0.0},
         "blocked": blocked}
    )  # fmt: skip


BLOCKED = {"obstacle": "person", "since": SINCE.isoformat(), "reason": "blocked by a person "
           "0.42 m ahead for 10 s", "at": {"x": 3.0, "y": 2.0}}  # fmt: skip


async def scene_wire(server: viser.ViserServer, *, seconds: float = 1.0) -> SceneWire:
    """Connect as a browser tab does and decode what the scene sends it."""
    wire = SceneWire()
    async with connect(
        f"ws://127.0.0.1:{server.get_port()}",
        subprotocols=[Subprotocol(f"viser-v{viser.__version__}")],
        max_size=None,
    ) as ws:
        await ws.send(msgspec.msgpack.encode(CAMERA_REPORT))
        deadline = time.monotonic() + seconds
        while time.monotonic() < deadline:
            with contextlib.suppress(TimeoutError):
                wire.feed(await asyncio.wait_for(ws.recv(), timeout=0.2))
    return wire


def test_a_beds_box_stands_over_its_footprint() -> None:
    bed = FloorObject(id="b", kind="bed", x_m=1.0, y_m=2.0, yaw_rad=math.pi / 2,
                      length_m=2.0, width_m=1.0, height_m=0.6)  # fmt: skip
    edges = box_edges(bed)
    assert edges.shape == (12, 2, 3)
    corners = {(round(float(x), 6), round(float(y), 6)) for x, y, _ in edges.reshape(-1, 3)}
    assert corners == {(0.5, 3.0), (1.5, 3.0), (1.5, 1.0), (0.5, 1.0)}  # turned 90 deg
    assert sorted({float(z) for z in edges[:, :, 2].ravel()}) == pytest.approx([0.0, 0.6])


def test_the_caption_says_what_blocks_the_robot_and_since_when() -> None:
    blocked = BlockedInfo.model_validate(BLOCKED)
    now = SINCE + timedelta(seconds=42)
    assert blocked_caption(blocked, now=now) == "blocked by a person since 09:30:05 (42 s)"
    later = blocked_caption(blocked, now=SINCE + timedelta(minutes=7))
    assert later == "blocked by a person since 09:30:05 (7 min)"
    unknown = BlockedInfo.model_validate({**BLOCKED, "obstacle": "obstacle"})
    assert blocked_caption(unknown, now=now).startswith("blocked by an obstacle since")


async def test_people_beds_and_a_blocked_robot_reach_the_browser(
    server: viser.ViserServer,
) -> None:
    scene = FleetScene(server)
    view = FleetView()
    view.load_robots([robot("tow-01", 3.6, blocked=BLOCKED), robot("tow-02", 8.0)], now_s=0.0)
    view.set_floor(FLOOR, now_s=0.0)
    scene.sync(view, now_s=0.5)
    wire = await scene_wire(server)

    people = wire.nodes["/floor/people"]
    assert people.visible and people.points == 2
    assert np.allclose(people.xyz, [[4.0, 2.0, 1.7], [6.5, 3.0, 1.7]], atol=3e-3)  # float16
    assert {tuple(c) for c in people.rgb} == {PERSON_RGB}
    parked = wire.nodes["/floor/parked"]
    assert parked.visible and parked.points == 24  # the bed's 12 edges
    xy = parked.xyz[:, :2]
    assert xy.min(axis=0).tolist() == pytest.approx([9.0 - 1.05, 2.0 - 0.48])
    assert xy.max(axis=0).tolist() == pytest.approx([9.0 + 1.05, 2.0 + 0.48])

    ring = wire.nodes["/floor/blocked"]
    assert ring.visible and {tuple(c) for c in ring.rgb} == {BLOCKED_RGB}
    around = np.hypot(ring.xyz[:, 0] - 3.6, ring.xyz[:, 1] - 2.0)
    assert np.count_nonzero(np.isclose(around, BLOCKED_RING_M, atol=1e-4)) >= 48  # the ring
    # the line to the person it reported ends on (3.0, 2.0), where a cross marks it
    assert np.min(np.hypot(ring.xyz[:, 0] - 3.0, ring.xyz[:, 1] - 2.0)) < 1e-4
    assert not np.any(np.hypot(ring.xyz[:, 0] - 8.0, ring.xyz[:, 1] - 2.0) < 1.0)  # tow-02
    label = wire.nodes["/floor/blocked_labels/tow-01"]
    assert label.text.startswith("blocked by a person since 09:30:05 (")
    assert "/floor/blocked_labels/tow-02" not in wire.nodes


async def test_an_unblocked_robot_and_a_silent_simulator_leave_nothing_drawn(
    server: viser.ViserServer,
) -> None:
    scene = FleetScene(server)
    view = FleetView()
    view.load_robots([robot("tow-01", 3.6, blocked=BLOCKED)], now_s=0.0)
    view.set_floor(FLOOR, now_s=0.0)
    scene.sync(view, now_s=0.5)
    view.load_robots([robot("tow-01", 3.6)], now_s=1.0)  # it drove on
    scene.sync(view, now_s=FLOOR_STALE_S + 0.5)  # and the simulator went quiet
    wire = await scene_wire(server)
    assert not wire.nodes["/floor/blocked"].visible
    assert "/floor/blocked_labels/tow-01" not in wire.nodes
    assert not wire.nodes["/floor/people"].visible
    assert not wire.nodes["/floor/parked"].visible
    assert view.fresh_floor(now_s=FLOOR_STALE_S + 0.5) is None
    assert view.fresh_floor(now_s=FLOOR_STALE_S - 0.5) == FLOOR
