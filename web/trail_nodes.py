"""A robot's fading trail as a chain of short line-segment nodes.

Resending a whole trail to every browser each time the robot moves would cost
about 7 kB per robot per update. Instead the trail is cut into chunks of
``CHUNK_POINTS`` consecutive points (by each point's running number, so chunks do
not shift as old points age out). A full chunk never changes shape again; only
the newest and oldest chunks are resent, and the fade is one colour per chunk,
quantised to ``FADE_LEVELS`` steps so it is resent only when it visibly changes.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import viser

from protocol.geometry import FloatArray
from web.fleet_view import Trail
from web.parts import polyline_segments
from web.route import fade_colors
from web.status import RGB

CHUNK_POINTS = 16
FADE_LEVELS = 12
Z_TRAIL_M = 0.006  # [m] just above the floor texture
TRAIL_WIDTH_PX = 3.0  # screen pixels, readable from the floor's overview


@dataclass(frozen=True)
class TrailChunk:
    points: FloatArray  # (n, 2), the chunk's points plus the next chunk's first one
    weight: float  # fade of the chunk's newest point, quantised


def trail_chunks(trail: Trail, now_s: float) -> dict[int, TrailChunk]:
    """Chunk number -> its polyline and fade weight (w = 1 - age / max_age, in
    ``FADE_LEVELS`` steps). Each chunk ends where the next one starts, so the drawn
    trail has no gaps."""
    xy = trail.xy()
    if len(xy) < 2:
        return {}
    fade = trail.fade(now_s)
    numbers = trail.first_index + np.arange(len(xy))
    chunk_of = numbers // CHUNK_POINTS
    out: dict[int, TrailChunk] = {}
    for chunk in np.unique(chunk_of):
        idx = np.nonzero(chunk_of == chunk)[0]
        stop = min(idx[-1] + 2, len(xy))  # include the next chunk's first point
        if stop - idx[0] < 2:
            continue
        weight = round(float(fade[idx[-1]]) * FADE_LEVELS) / FADE_LEVELS
        out[int(chunk)] = TrailChunk(xy[idx[0] : stop], weight)
    return out


class TrailNodes:
    def __init__(self, scene: viser.SceneApi, prefix: str, rgb: RGB) -> None:
        self.scene = scene
        self.prefix = prefix
        self.rgb = rgb
        self.nodes: dict[int, Any] = {}
        self._sent: dict[int, tuple[bytes, RGB]] = {}

    def update(self, trail: Trail, floor_rgb: RGB, now_s: float) -> int:
        """Bring the chunk nodes in line with the trail; returns how many were (re)sent."""
        trail.prune(now_s)
        chunks = trail_chunks(trail, now_s)
        for gone in set(self.nodes) - set(chunks):
            self.nodes.pop(gone).remove()
            self._sent.pop(gone, None)
        sent = 0
        for number, chunk in chunks.items():
            seg = polyline_segments(chunk.points, Z_TRAIL_M).astype(np.float32)
            r, g, b = fade_colors(self.rgb, floor_rgb, np.array([chunk.weight]))[0]
            color: RGB = (int(r), int(g), int(b))
            key = (seg.tobytes(), color)
            if self._sent.get(number) == key:
                continue
            node = self.nodes.get(number)
            if node is None:
                self.nodes[number] = self.scene.add_line_segments(
                    f"{self.prefix}/{number}",
                    seg,
                    color,
                    thickness=TRAIL_WIDTH_PX,
                    thickness_units="screen",
                )
            else:
                old_seg, old_color = self._sent[number]
                if old_seg != key[0]:
                    node.points = seg
                if old_color != color:
                    node.colors = np.array(color, dtype=np.uint8)
            self._sent[number] = key
            sent += 1
        return sent

    def remove(self) -> None:
        for node in self.nodes.values():
            node.remove()
        self.nodes.clear()
        self._sent.clear()
