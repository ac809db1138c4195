"""The fleet's overlays drawn as one scene node per KIND, not one per robot.

Every scene node is a draw call in the browser, and software WebGL draws few of
them a second. So all robots' waypoints are one point cloud (``/paths/waypoints``),
all planned route legs one batch of line segments (``/paths/routes``), all virtual
arcs another (``/paths/arcs``) and all trails two (``/paths/trails/body`` and
``/paths/trails/head``, see ``FleetTrails``): five draw calls for the fleet's
overlays, whatever its size. Each robot's part is kept apart; a node is rebuilt
(concatenated and resent) only when one of its robots' parts changed, at most once
a frame (``flush``), and hidden while no robot has anything to draw in it.
"""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
import viser

from web.fleet_view import Trail
from web.status import RGB
from web.trail_nodes import BODY_REFRESH_S, TRAIL_WIDTH_PX, Segments, TrailParts

Part = tuple[np.ndarray, np.ndarray]  # float32 points, uint8 colours of the same shape


class FleetLayer:
    """One node named ``name`` drawing every robot's part of one overlay kind: a
    point cloud ((N, 3) points, a colour per point) or line segments ((N, 2, 3),
    a colour per end)."""

    def __init__(
        self, scene: viser.SceneApi, name: str, kind: Literal["points", "segments"], **style: Any
    ) -> None:
        self.kind = kind
        shape = (0, 3) if kind == "points" else (0, 2, 3)
        self._empty: Part = (np.zeros(shape, np.float32), np.zeros(shape, np.uint8))
        if kind == "points":
            self.node: Any = scene.add_point_cloud(
                name, np.zeros((1, 3), np.float32), (0, 0, 0), visible=False, **style
            )
        else:
            placeholder = np.array([[[0.0, 0.0, 0.0], [0.0, 0.0, 0.01]]], dtype=np.float32)
            self.node = scene.add_line_segments(
                name, placeholder, (0, 0, 0), thickness_units="screen", visible=False, **style
            )
        self.parts: dict[str, Part] = {}
        self._rgb: dict[str, RGB] = {}  # the colour of each part put by ``put_rgb``
        self.dirty = False
        self.sends = 0  # how many times the node was resent (for tests and benches)

    @property
    def name(self) -> str:
        return str(self.node.name)

    def put(self, robot_id: str, points: np.ndarray, colors: np.ndarray) -> bool:
        """Set a robot's part; True when it differs from what it was."""
        part = (np.asarray(points, np.float32), np.asarray(colors, np.uint8))
        if len(part[0]) == 0:
            return self.drop(robot_id)
        old = self.parts.get(robot_id)
        if old is not None and all(_same(a, b) for a, b in ((old[0], part[0]), (old[1], part[1]))):
            return False
        self.parts[robot_id] = part
        self.dirty = True
        return True

    def put_rgb(self, robot_id: str, points: np.ndarray, rgb: RGB) -> bool:
        """A part in one colour (called every frame for every robot, so an unchanged
        part is told apart before any colour array is built)."""
        points = np.asarray(points, np.float32)
        old = self.parts.get(robot_id)
        if old is not None and self._rgb.get(robot_id) == rgb and _same(old[0], points):
            return False
        self._rgb[robot_id] = rgb
        return self.put(robot_id, points, np.broadcast_to(np.array(rgb, np.uint8), points.shape))

    def drop(self, robot_id: str) -> bool:
        if self.parts.pop(robot_id, None) is None:
            return False
        self.dirty = True
        return True

    def part(self, robot_id: str) -> Part:
        return self.parts.get(robot_id, self._empty)

    def flush(self) -> bool:
        """Resend the node when a part changed; True when it was resent."""
        if not self.dirty:
            return False
        self.dirty = False
        self.sends += 1
        ids = sorted(self.parts)
        if not ids:
            self.node.visible = False
            return True
        self.node.points = np.concatenate([self.parts[i][0] for i in ids])
        self.node.colors = np.concatenate([self.parts[i][1] for i in ids])
        if not self.node.visible:
            self.node.visible = True
        return True

    def remove(self) -> None:
        self.node.remove()


def _same(a: np.ndarray, b: np.ndarray) -> bool:
    return a.shape == b.shape and np.array_equal(a, b)


class FleetTrails:
    """Every robot's trail in two nodes: ``{prefix}/body``, each trail up to the fleet's
    last refresh with its fade, resent whole every ``BODY_REFRESH_S``; and
    ``{prefix}/head``, the few points each robot added since, resent as robots move
    (small: a moving robot costs what its own head node did before)."""

    def __init__(self, scene: viser.SceneApi, prefix: str) -> None:
        style = {"thickness": TRAIL_WIDTH_PX}
        self.body = FleetLayer(scene, f"{prefix}/body", "segments", **style)
        self.head = FleetLayer(scene, f"{prefix}/head", "segments", **style)
        self.robots: dict[str, TrailParts] = {}
        self._body_s = -np.inf

    def sync(self, trails: dict[str, tuple[Trail, RGB]], floor_rgb: RGB, now_s: float) -> int:
        """Bring both nodes in line with every robot's trail (and its colour); returns
        how many nodes were resent."""
        refresh = now_s - self._body_s >= BODY_REFRESH_S
        if refresh:
            self._body_s = now_s
        for gone in set(self.robots) - set(trails):
            del self.robots[gone]
            self.body.drop(gone)
            self.head.drop(gone)
        for robot_id, (trail, rgb) in trails.items():
            parts = self.robots.get(robot_id)
            if parts is None:
                parts = self.robots[robot_id] = TrailParts(rgb)
            if not parts.changed(trail, refresh_body=refresh):
                continue  # a robot standing still costs nothing
            if (body := parts.update(trail, floor_rgb, now_s, refresh_body=refresh)) is not None:
                self._put(self.body, robot_id, body)
            self._put(self.head, robot_id, parts.head)
        return int(self.body.flush()) + int(self.head.flush())

    @staticmethod
    def _put(layer: FleetLayer, robot_id: str, segments: Segments) -> None:
        layer.put(robot_id, *segments)

    @property
    def layers(self) -> list[FleetLayer]:
        return [self.body, self.head]
