"""A robot's fading trail cut in two: the body and the head.

Every scene node is a draw call in the browser, and software WebGL draws few of
them a second, so the fleet's trails are two nodes whatever their number and
length (``web.overlays.FleetTrails``): the *body*,
every point up to its last refresh with a colour per point fading into the floor,
resent whole at most every ``BODY_REFRESH_S``; and the *head*, the few points added
since, resent as the robot moves (a handful of segments, so a moving robot costs
little bandwidth). The head starts at the body's last point, so the drawn trail
has no gap. This module cuts one robot's trail; the fleet's nodes gather the cuts.
"""

from __future__ import annotations

import numpy as np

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


class TrailParts:
    """One robot's trail cut into its *body* (every point up to the fleet's last
    refresh) and its *head* (the points added since, starting at the body's last
    point, so the drawn trail has no gap). It holds segments, not nodes: the fleet's
    trails are drawn together (``web.overlays.FleetTrails``)."""

    def __init__(self, rgb: RGB) -> None:
        self.rgb = rgb
        empty = np.zeros((0, 2, 3))
        self.head: Segments = (empty.astype(np.float32), empty.astype(np.uint8))
        self._body_end: int | None = None  # running number of the body's last point
        self._added = -1

    def update(
        self, trail: Trail, floor_rgb: RGB, now_s: float, *, refresh_body: bool
    ) -> Segments | None:
        """Recut the trail (unless it neither grew nor is to be refreshed: see
        ``changed``); returns the new body when it is to be resent (a refresh, the
        first call, or a trail that restarted after a jump), else None."""
        if not self.changed(trail, refresh_body=refresh_body):
            return None
        self._added = trail.added
        trail.prune(now_s)
        xy, fade = trail.xy(), trail.fade(now_s)
        first, last = trail.first_index, trail.added - 1
        if refresh_body or self._body_end is None or not first <= self._body_end <= last:
            self._body_end = last
            self.head = trail_segments(xy[:0], fade[:0], self.rgb, floor_rgb)
            return trail_segments(xy, fade, self.rgb, floor_rgb)
        start = self._body_end - first
        self.head = trail_segments(xy[start:], fade[start:], self.rgb, floor_rgb)
        return None

    def changed(self, trail: Trail, *, refresh_body: bool) -> bool:
        """Whether ``update`` would recut: the trail grew, or its body is refreshed."""
        return refresh_body or trail.added != self._added
