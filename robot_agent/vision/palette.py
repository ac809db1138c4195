"""The quantised palette as the lane test sees it: white balance and mixed tape/floor pixels.

Two steps between K-means and the HSV test, shared by both quantisers:

1. White balance against the floor (von Kries): the floor is the most
   populous unsaturated centroid f; with the map's tile colour t,
   gain_c = (t_c / mean(t)) / (f_c / mean(f)). Only the colour cast of the
   lighting and of the camera's white balance is removed, not brightness, so
   hues land where calibration put them and glare (added white light) stays
   unsaturated. Clipped glare is the exception (balancing tints it), so a lane
   centroid must also be saturated as seen.
2. Mixed-pixel clusters dissolved. Pixels on a tape edge are part tape, part
   floor; their colours lie on the segment from the floor centroid F to the
   tape's main centroid T. K-means often spends a cluster or two on them, and
   whether such a cluster exists, and on which side of the saturation
   threshold it falls, differs between equally good clusterings: the mask
   edge moves by a whole pixel column along a straight tape. Centroids inside
   the tube around F-T (projection 3-97 %, within 18 % of |T - F| of the
   segment, fewer pixels than T: a bigger cluster there is a floor shade) are
   therefore removed, and every colour inside the tube is quantised to F or
   T, whichever is nearer: the tape edge sits at half coverage for any
   clustering, whatever other cluster (glare-bleached tape, say) lies close.
   Measured on the test courses this lifts the fast-vs-reference mask IoU
   from about 0.96 to about 0.98.
   The tube holds mixes, not floor shades. A shadowed floor is the floor
   under less light, k F with 0 <= k < 1, on the segment from black to F; for
   a dark tape that segment runs close beside F-T (the tape is darker than
   the floor more than it is coloured), and under harsh light a shade at
   k ~ 0.5 lies inside the tube past half way, so the tube rule called it
   tape: half a frame of shadowed floor passed for purple (``bench rides``
   seed 2195, the trace turned into it). A colour nearer the shade segment
   0-F than the mix segment F-T is a shade and is outside the tube.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robot_agent.vision.lane_mask import LaneColor, palette_lane_flags

Points = NDArray[np.float64]

MIX_MARGIN = 0.03  # projections within this of F or T are shades of them, not mixes
MIX_TUBE = 0.18  # tube radius around F-T as a share of |T - F|


@dataclass(frozen=True, slots=True)
class MixAxis:
    """The segment from the floor centroid F to the tape centroid T (balanced BGR)."""

    floor: NDArray[np.float64]
    tape: NDArray[np.float64]
    # T - F, |T - F|^2 and |T - F|, set once: every frame asks for them per colour batch
    _d: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    _dd: float = field(init=False, repr=False, compare=False)
    _length: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        d = self.tape - self.floor
        object.__setattr__(self, "_d", d)
        object.__setattr__(self, "_dd", float(d @ d))
        object.__setattr__(self, "_length", float(np.linalg.norm(d)))

    @property
    def length(self) -> float:
        return self._length

    def coordinates(
        self, x: NDArray[np.float64]
    ) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Projection a (0 at F, 1 at T) and distance from the segment's line, both in
        units of |T - F|."""
        d = self._d
        a = (x - self.floor) @ d / self._dd
        v = self.floor + a[:, None] * d - x
        off = np.sqrt((v * v).sum(axis=1)) / self._length  # np.linalg.norm's own sum
        return a, off

    def shade_offset(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Distance from the floor's shades k F (0 <= k <= 1), in units of |T - F|."""
        f = self.floor
        k = np.clip(x @ f / max(float(f @ f), 1e-9), 0.0, 1.0)
        v = k[:, None] * f - x
        return np.sqrt((v * v).sum(axis=1)) / self._length

    def inside(
        self, a: NDArray[np.float64], off: NDArray[np.float64], shade: NDArray[np.float64]
    ) -> NDArray[np.bool_]:
        """Mixes: projected between F and T, near the segment, and nearer it than the
        floor's shades."""
        return (a > MIX_MARGIN) & (a < 1.0 - MIX_MARGIN) & (off < MIX_TUBE) & (off < shade)


@dataclass(frozen=True, slots=True)
class LanePalette:
    """A quantisation's centroids prepared for one lane colour."""

    gains_bgr: NDArray[np.float64]  # (3,) white-balance gains
    centres_bgr: NDArray[np.float64]  # (k, 3) balanced centroid colours
    lane: NDArray[np.bool_]  # (k,) the HSV test of each balanced centroid
    keep: NDArray[np.bool_]  # (k,) False for dissolved mixed-pixel clusters
    axis: MixAxis | None  # floor-tape segment, None when no tape or no floor colour
    # the kept centroids, their |c|^2 and the columns of the lane / other ones, set
    # once: each frame classifies its colour bins and then its doubtful pixels
    _kept: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    _kept_c2: NDArray[np.float64] = field(init=False, repr=False, compare=False)
    _lane_cols: NDArray[np.intp] = field(init=False, repr=False, compare=False)
    _other_cols: NDArray[np.intp] = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        kept = np.flatnonzero(self.keep)
        c = self.centres_bgr[kept]
        lane = self.lane[kept]
        object.__setattr__(self, "_kept", c)
        object.__setattr__(self, "_kept_c2", (c * c).sum(axis=1))
        object.__setattr__(self, "_lane_cols", np.flatnonzero(lane))
        object.__setattr__(self, "_other_cols", np.flatnonzero(~lane))

    def _d2(self, x: NDArray[np.float64]) -> NDArray[np.float64]:
        """Squared distance of each colour to each kept centroid."""
        c = self._kept
        return (x * x).sum(axis=1)[:, None] - 2.0 * (x @ c.T) + self._kept_c2

    def classify(self, colours_bgr: NDArray[Any]) -> NDArray[np.uint8]:
        """0/255 per raw colour: the HSV verdict of its nearest kept centroid."""
        return self.classify_with_margin(colours_bgr)[0]

    def classify_with_margin(
        self, colours_bgr: NDArray[Any]
    ) -> tuple[NDArray[np.uint8], NDArray[np.float64]]:
        """Verdicts, and a distance (colour units) within which a colour gets the same
        verdict (triangle inequality on the nearest-centroid rule and the tube rule).

        A colour is lane if its nearest kept centroid passes the HSV test, except
        inside the floor-tape tube, where it is lane past half way from F to T:
        mixed pixels are decided by F and T alone, whichever other cluster
        (glare-bleached tape, say) happens to lie near them.
        """
        x = np.asarray(colours_bgr, np.float64).reshape(-1, 3) * self.gains_bgr
        d = np.sqrt(np.maximum(self._d2(x), 0.0))
        inf = np.full(len(x), np.inf)
        lane, other = self._lane_cols, self._other_cols
        d_lane = d[:, lane].min(axis=1) if len(lane) else inf
        d_other = d[:, other].min(axis=1) if len(other) else inf
        is_lane = d_lane < d_other
        margin = np.abs(d_lane - d_other)
        margin = np.where(np.isfinite(margin), margin, np.inf) / 2.0  # both distances move
        if self.axis is not None:
            is_lane, margin = self._tube_rule(x, is_lane, margin)
        return np.where(is_lane, 255, 0).astype(np.uint8), margin

    def _tube_rule(
        self, x: NDArray[np.float64], nearest_lane: NDArray[np.bool_], nearest_margin: Points
    ) -> tuple[NDArray[np.bool_], Points]:
        """Apply the tube rule and bound how far a colour may move without a new verdict.

        a and off change by at most |dx| / |T - F|. Inside the tube the verdict
        holds while a stays on its side of 1/2 and x stays inside; outside, while
        the nearest-centroid verdict holds and x stays outside. Where both rules
        agree, crossing the tube wall changes nothing: both rules holding suffices.
        """
        assert self.axis is not None
        length = self.axis.length
        a, off = self.axis.coordinates(x)
        shade = self.axis.shade_offset(x)
        tube = self.axis.inside(a, off, shade)
        by_tube = a >= 0.5
        # off - shade changes by up to twice |dx| / |T - F|: half of it is the distance
        wall = length * np.minimum.reduce(
            [
                np.abs(a - MIX_MARGIN),
                np.abs(a - 1.0 + MIX_MARGIN),
                np.abs(off - MIX_TUBE),
                np.abs(off - shade) / 2.0,
            ]
        )
        half = length * np.abs(a - 0.5)
        own = np.where(tube, np.minimum(half, wall), np.minimum(nearest_margin, wall))
        both = np.where(by_tube == nearest_lane, np.minimum(half, nearest_margin), 0.0)
        return np.where(tube, by_tube, nearest_lane), np.maximum(own, both)

    def requantize(self, colours_bgr: NDArray[Any]) -> NDArray[np.uint8]:
        """The balanced colour each raw colour is quantised to (the image the paper's
        HSV step reads): its nearest kept centroid, or F or T inside the tube."""
        x = np.asarray(colours_bgr, np.float64).reshape(-1, 3) * self.gains_bgr
        out = self._kept[np.argmin(self._d2(x), axis=1)]
        if self.axis is not None:
            a, off = self.axis.coordinates(x)
            tube = self.axis.inside(a, off, self.axis.shade_offset(x))
            ends = np.where((a >= 0.5)[:, None], self.axis.tape, self.axis.floor)
            out = np.where(tube[:, None], ends, out)
        return np.clip(np.rint(out), 0, 255).astype(np.uint8)


def saturation(palette_bgr: NDArray[np.uint8]) -> NDArray[np.float64]:
    """HSV saturation (0..255) of each colour: 255 (max - min) / max."""
    pal = palette_bgr.astype(np.float64)
    top = pal.max(axis=1)
    return np.where(top > 0, 255.0 * (top - pal.min(axis=1)) / np.maximum(top, 1.0), 0.0)


def floor_gains(
    palette_bgr: NDArray[np.uint8],
    counts: NDArray[np.int64],
    floor_bgr: tuple[int, int, int],
    *,
    max_gain: float,
) -> NDArray[np.float64]:
    """Per-channel gains giving the floor centroid the map's tile chromaticity (step 1)."""
    pal = palette_bgr.astype(np.float64) + 1.0
    spread = pal.max(axis=1) - pal.min(axis=1)
    grey = spread <= 0.4 * pal.max(axis=1)  # saturation below ~100/255
    pool = np.where(grey, counts, -1) if np.any(grey & (counts > 0)) else counts
    f = pal[int(np.argmax(pool))]
    t = np.asarray(floor_bgr, np.float64) + 1.0
    gains = (t / t.mean()) / (f / f.mean())
    return np.clip(gains, 1.0 / max_gain, max_gain)


def mix_axis(
    centres_bgr: NDArray[np.float64], counts: NDArray[np.int64], lane: NDArray[np.bool_]
) -> tuple[MixAxis | None, int]:
    """The floor-tape segment: most populous lane centroid T, most populous other F."""
    if not lane.any() or lane.all():
        return None, -1
    lanes, others = np.flatnonzero(lane), np.flatnonzero(~lane)
    t_index = int(lanes[np.argmax(counts[lanes])])
    axis = MixAxis(centres_bgr[others[np.argmax(counts[others])]], centres_bgr[t_index])
    return (axis if axis.length > 1e-6 else None), t_index


def mixed_clusters(
    centres_bgr: NDArray[np.float64], counts: NDArray[np.int64], lane: NDArray[np.bool_]
) -> NDArray[np.bool_]:
    """True for centroids inside the tube between the floor F and the tape T (step 2)."""
    return _inside_tube(centres_bgr, counts, *mix_axis(centres_bgr, counts, lane))


def _inside_tube(
    centres_bgr: NDArray[np.float64], counts: NDArray[np.int64], axis: MixAxis | None, t_index: int
) -> NDArray[np.bool_]:
    if axis is None:
        return np.zeros(len(centres_bgr), dtype=bool)
    a, off = axis.coordinates(centres_bgr)
    # edge pixels are fewer than the tape's own: a bigger cluster is a floor shade
    inside = axis.inside(a, off, axis.shade_offset(centres_bgr))
    return inside & (counts < counts[t_index])


def lane_palette(
    palette_bgr: NDArray[np.uint8],
    counts: NDArray[np.int64],
    color: LaneColor,
    *,
    floor_bgr: tuple[int, int, int] | None,
    max_gain: float,
) -> LanePalette:
    """Balance (unless ``floor_bgr`` is None), run the HSV test, dissolve mixed clusters."""
    gains = np.ones(3)
    if floor_bgr is not None:
        gains = floor_gains(palette_bgr, counts, floor_bgr, max_gain=max_gain)
    balanced = np.clip(np.rint(palette_bgr * gains), 0, 255).astype(np.uint8)
    # glare is (partly) clipped light: balancing it tints it, and a yellowish tint
    # passes for a yellow tape; a tape is saturated before balancing too
    lane = (palette_lane_flags(balanced, color) > 0) & (saturation(palette_bgr) >= color.s_min)
    centres = balanced.astype(np.float64)
    axis, t_index = mix_axis(centres, counts, lane)
    keep = ~_inside_tube(centres, counts, axis, t_index)
    return LanePalette(gains, centres, lane, keep, axis)
