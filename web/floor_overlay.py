"""People, parked beds and carts, and the robots they block, on the dashboard's floor.

What a dashboard can know of them depends on who tells it. A robot held by its
protective field longer than its limit reports ``blocked`` (docs/agent-link.md):
what it takes the obstacle for, since when, and where its depth camera saw it;
the dispatcher keeps that on the robot's row (``RobotInfo.blocked``), so a real
deployment draws it too. People walking and beds parked elsewhere only a simulator
knows: it may publish them (``protocol.floor_objects.FloorSnapshot``, read by
``web.floor_feed``), and then they are drawn as well, until the feed goes quiet.

Four nodes for the whole floor (each node is a draw call, web/overlays.py):

- ``/floor/people``: one disc per person, at head height so robots do not hide it;
- ``/floor/parked``: each bed or cart a wireframe box over its footprint;
- ``/floor/blocked``: a red ring round every blocked robot, a line from it to what
  it reported and a cross there;
- ``/floor/blocked_labels/<robot>``: what blocks it and since when (one label each).
"""

from __future__ import annotations

import math
from datetime import UTC, datetime

import numpy as np
import viser

from protocol.floor_objects import FloorObject, FloorSnapshot
from protocol.geometry import Pose2D
from web.fleet_view import FLOOR_STALE_S as FLOOR_STALE_S  # re-exported for the tests
from web.models import BlockedInfo, RobotInfo
from web.overlays import FleetLayer
from web.status import RGB, blocked_caption

PERSON_RGB: RGB = (236, 120, 40)
PARKED_RGB: dict[str, RGB] = {"bed": (120, 140, 170), "cart": (150, 110, 70)}
BLOCKED_RGB: RGB = (220, 30, 30)
BLOCKED_RING_M = 0.45  # [m] round the robot's centre: outside its 0.56 x 0.46 m body
RING_SIDES = 24
CROSS_M = 0.15  # [m] half the arms of the cross where the obstacle was seen
Z_BLOCKED_M = 0.06  # [m] above the route and waypoint overlays

Segments = tuple[np.ndarray, np.ndarray]


def people_points(snapshot: FloorSnapshot) -> tuple[np.ndarray, np.ndarray]:
    """(N, 3) positions (at each person's height) and colours of the people."""
    people = [o for o in snapshot.objects if o.kind == "person"]
    xyz = np.array([(p.x_m, p.y_m, p.height_m) for p in people], np.float32).reshape(-1, 3)
    return xyz, np.broadcast_to(np.array(PERSON_RGB, np.uint8), xyz.shape).copy()


def box_edges(obj: FloorObject) -> np.ndarray:
    """(12, 2, 3): the edges of the box over a bed's or cart's footprint."""
    c, s = math.cos(obj.yaw_rad), math.sin(obj.yaw_rad)
    hx, hy = obj.length_m / 2.0, obj.width_m / 2.0
    corners = [(obj.x_m + c * x - s * y, obj.y_m + s * x + c * y) for x, y in
               ((hx, hy), (-hx, hy), (-hx, -hy), (hx, -hy))]  # fmt: skip
    low = [(x, y, 0.0) for x, y in corners]
    high = [(x, y, obj.height_m) for x, y in corners]
    edges = [(ring[k], ring[(k + 1) % 4]) for ring in (low, high) for k in range(4)]
    edges += list(zip(low, high, strict=True))
    return np.array(edges, np.float32)


def parked_segments(snapshot: FloorSnapshot) -> Segments:
    """Every parked bed and cart as box edges, coloured by kind."""
    boxes = [o for o in snapshot.objects if o.kind != "person"]
    if not boxes:
        return np.zeros((0, 2, 3), np.float32), np.zeros((0, 2, 3), np.uint8)
    points = np.concatenate([box_edges(o) for o in boxes])
    colors = np.concatenate(
        [np.broadcast_to(np.array(PARKED_RGB[o.kind], np.uint8), (12, 2, 3)) for o in boxes]
    )
    return points, colors


def blocked_segments(pose: Pose2D, blocked: BlockedInfo) -> np.ndarray:
    """(N, 2, 3): a ring round the robot and, where it reported the obstacle, a line
    to it and a cross on it."""
    a = np.linspace(0.0, 2.0 * math.pi, RING_SIDES + 1)
    ring = np.column_stack(
        [pose.x_m + BLOCKED_RING_M * np.cos(a), pose.y_m + BLOCKED_RING_M * np.sin(a)]
    )
    xy = [(ring[k], ring[k + 1]) for k in range(RING_SIDES)]
    if blocked.at is not None:
        ox, oy = blocked.at.x, blocked.at.y
        heading = math.atan2(oy - pose.y_m, ox - pose.x_m)
        edge = (
            pose.x_m + BLOCKED_RING_M * math.cos(heading),
            pose.y_m + BLOCKED_RING_M * math.sin(heading),
        )
        xy.append((np.array(edge), np.array((ox, oy))))
        d = CROSS_M / math.sqrt(2.0)
        xy.append((np.array((ox - d, oy - d)), np.array((ox + d, oy + d))))
        xy.append((np.array((ox - d, oy + d)), np.array((ox + d, oy - d))))
    seg = np.array([[[*p, Z_BLOCKED_M], [*q, Z_BLOCKED_M]] for p, q in xy], np.float32)
    return seg


class FloorOverlay:
    """The four kinds of node of the module docstring, kept in line with the view."""

    def __init__(self, scene: viser.SceneApi) -> None:
        self.scene = scene
        self.people = FleetLayer(
            scene, "/floor/people", "points", point_size=0.45, point_shape="circle"
        )
        self.parked = FleetLayer(scene, "/floor/parked", "segments", thickness=3.0)
        self.blocked = FleetLayer(scene, "/floor/blocked", "segments", thickness=5.0)
        self.labels: dict[str, viser.LabelHandle] = {}
        self._captions: dict[str, str] = {}

    def sync(
        self,
        *,
        snapshot: FloorSnapshot | None,
        robots: dict[str, RobotInfo],
        poses: dict[str, Pose2D],
        now: datetime | None = None,
    ) -> None:
        """``snapshot``: the simulator's floor if it is fresh, else None (nothing drawn)."""
        now = now or datetime.now(UTC)
        if snapshot is None:
            self.people.drop("floor")
            self.parked.drop("floor")
        else:
            self.people.put("floor", *people_points(snapshot))
            self.parked.put("floor", *parked_segments(snapshot))
        held = {
            rid: (poses[rid], r.blocked)
            for rid, r in robots.items()
            if r.blocked is not None and rid in poses
        }
        for rid in set(self.blocked.parts) - set(held):
            self.blocked.drop(rid)
        for rid, (pose, blocked) in held.items():
            self.blocked.put_rgb(rid, blocked_segments(pose, blocked), BLOCKED_RGB)
        self._sync_labels(held, now)
        for layer in (self.people, self.parked, self.blocked):
            layer.flush()

    def _sync_labels(self, held: dict[str, tuple[Pose2D, BlockedInfo]], now: datetime) -> None:
        for rid in set(self.labels) - set(held):
            self.labels.pop(rid).remove()
            self._captions.pop(rid, None)
        for rid, (pose, blocked) in held.items():
            caption = blocked_caption(blocked, now=now)
            position = (pose.x_m, pose.y_m - BLOCKED_RING_M, 0.5)
            label = self.labels.get(rid)
            if label is None:
                self.labels[rid] = self.scene.add_label(
                    f"/floor/blocked_labels/{rid}",
                    caption,
                    position=position,
                    font_screen_scale=0.8,
                    anchor="top-center",
                )
            else:
                if self._captions.get(rid) != caption:
                    label.text = caption
                if tuple(label.position) != position:
                    label.position = position
            self._captions[rid] = caption

    def node_names(self) -> set[str]:
        names = {layer.name for layer in (self.people, self.parked, self.blocked)}
        return names | {label.name for label in self.labels.values()}
