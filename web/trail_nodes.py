"""A robot's fading trail as two line-segment nodes: the body and the head.

Every scene node is a draw call in the browser, and software WebGL draws few of
them a second, so a trail is at most two nodes whatever its length: the *body*,
every point up to its last refresh with a colour per point fading into the floor,
resent whole at most every ``BODY_REFRESH_S``; and the *head*, the few points added
since, resent as the robot moves (a handful of segments, so a moving robot costs
little bandwidth). The head starts at the body's last point, so the drawn trail
has no gap. Both nodes are updated in place; an empty one is hidden.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import viser

from protocol.geometry import FloatArray
from web.fleet_view import Trail
from web.parts import polyline_segments, simplified
from web.route import fade_colors
from web.status import RGB

FADE_LEVELS = 12  # the fade is quantised so unchanged colours are not resent
BODY_REFRESH_S = 1.0  # [s] the fade changes slowly; the whole trail is resent at 1 Hz
Z_TRAIL_M = 0.006  # [m] just above the floor texture
TRAIL_WIDTH_PX = 3.0  # screen pixels, readable from the floor's overview
SIMPLIFY_M = 0.01  # [m] points within 1 cm of a straight run are not drawn

Segments = tuple[np.ndarray, np.ndarray]  # (N, 2, 3) float32 points, (N, 2, 3) uint8 colours


def trail_segments(xy: FloatArray, fade: FloatArray, rgb: RGB, floor_rgb: RGB) -> Segments:
    """Line segments of a polyline with a colour per point: c = floor + w (rgb - floor),
    w the point's fade quantised to ``FADE_LEVELS`` steps. Points within ``SIMPLIFY_M``
    of a straight run are dropped (the colour runs on smoothly between the kept ones).
    """
    keep = simplified(xy, SIMPLIFY_M)
    xy, fade = np.asarray(xy)[keep], np.asarray(fade)[keep]
    seg = polyline_segments(xy, Z_TRAIL_M).astype(np.float32)
    if len(seg) == 0:
        return seg, np.zeros((0, 2, 3), dtype=np.uint8)
    weights = np.round(np.asarray(fade, dtype=np.float64) * FADE_LEVELS) / FADE_LEVELS
    per_point = fade_colors(rgb, floor_rgb, weights).astype(np.uint8)
    colors = np.stack([per_point[:-1], per_point[1:]], axis=1)
    return seg, colors


class TrailNodes:
    """The two nodes of one robot's trail, ``{prefix}/body`` and ``{prefix}/head``."""

    def __init__(self, scene: viser.SceneApi, prefix: str, rgb: RGB) -> None:
        self.scene = scene
        self.prefix = prefix
        self.rgb = rgb
        self.nodes: dict[str, Any] = {
            part: scene.add_line_segments(
                f"{prefix}/{part}",
                np.zeros((1, 2, 3), dtype=np.float32),
                rgb,
                thickness=TRAIL_WIDTH_PX,
                thickness_units="screen",
                visible=False,
            )
            for part in ("body", "head")
        }
        self._sent: dict[str, tuple[bytes, bytes]] = {}
        self._body_end: int | None = None  # running number of the body's last point
        self._body_s = -np.inf

    def update(self, trail: Trail, floor_rgb: RGB, now_s: float) -> int:
        """Bring both nodes in line with the trail; returns how many were (re)sent."""
        trail.prune(now_s)
        xy = trail.xy()
        first, last = trail.first_index, trail.added - 1
        fade = trail.fade(now_s)
        stale = (
            self._body_end is None
            or now_s - self._body_s >= BODY_REFRESH_S
            or not first <= self._body_end <= last  # the trail restarted after a jump
        )
        if stale:
            self._body_end, self._body_s = last, now_s
            sent = self._put("body", trail_segments(xy, fade, self.rgb, floor_rgb))
            return sent + self._put("head", trail_segments(xy[:0], fade[:0], self.rgb, floor_rgb))
        assert self._body_end is not None
        start = self._body_end - first
        return self._put("head", trail_segments(xy[start:], fade[start:], self.rgb, floor_rgb))

    def _put(self, part: str, segments: Segments) -> int:
        seg, colors = segments
        key = (seg.tobytes(), colors.tobytes())
        if self._sent.get(part) == key:
            return 0
        self._sent[part] = key
        node = self.nodes[part]
        if len(seg) == 0:
            node.visible = False
            return 1
        node.points = seg
        node.colors = colors
        if not node.visible:
            node.visible = True
        return 1

    def remove(self) -> None:
        for node in self.nodes.values():
            node.remove()
        self._sent.clear()
