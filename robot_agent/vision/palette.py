"""The quantised palette as the lane test sees it: white balance and mixed-pixel clusters.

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
   segment) are therefore removed and their pixels re-quantised to the nearest
   remaining centroid, which puts the tape edge at half coverage, midway
   between T and F, for any clustering.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import NDArray

from robot_agent.vision.lane_mask import LaneColor, palette_lane_flags

MIX_MARGIN = 0.03  # projections within this of F or T belong to them, not to the mix
MIX_TUBE = 0.18  # tube radius around F-T as a share of |T - F|


@dataclass(frozen=True, slots=True)
class LanePalette:
    """A quantisation's centroids prepared for one lane colour."""

    gains_bgr: NDArray[np.float64]  # (3,) white-balance gains
    centres_bgr: NDArray[np.float64]  # (k, 3) balanced centroid colours
    lane: NDArray[np.bool_]  # (k,) the HSV test of each balanced centroid
    keep: NDArray[np.bool_]  # (k,) False for dissolved mixed-pixel clusters

    def classify(self, colours_bgr: NDArray[Any]) -> NDArray[np.uint8]:
        """0/255 per raw colour: the HSV verdict of its nearest kept centroid."""
        return self.classify_with_margin(colours_bgr)[0]

    def classify_with_margin(
        self, colours_bgr: NDArray[Any]
    ) -> tuple[NDArray[np.uint8], NDArray[np.float64]]:
        """Verdicts, and how much nearer (colour units) the winning side's nearest
        centroid is than the other side's: a colour within half that distance of
        this one gets the same verdict (triangle inequality)."""
        x = np.asarray(colours_bgr, np.float64).reshape(-1, 3) * self.gains_bgr
        kept = np.flatnonzero(self.keep)
        c = self.centres_bgr[kept]
        d2 = (x * x).sum(axis=1)[:, None] - 2.0 * (x @ c.T) + (c * c).sum(axis=1)
        d = np.sqrt(np.maximum(d2, 0.0))
        lane = self.lane[kept]
        inf = np.full(len(x), np.inf)
        d_lane = d[:, lane].min(axis=1) if lane.any() else inf
        d_other = d[:, ~lane].min(axis=1) if (~lane).any() else inf
        verdict = np.where(d_lane < d_other, 255, 0).astype(np.uint8)
        margin = np.abs(d_lane - d_other)
        return verdict, np.where(np.isfinite(margin), margin, np.inf)

    def requantize(self, colours_bgr: NDArray[Any]) -> NDArray[np.uint8]:
        """The balanced colour of each raw colour's nearest kept centroid (the image the
        paper's HSV step reads)."""
        x = np.asarray(colours_bgr, np.float64).reshape(-1, 3) * self.gains_bgr
        kept = np.flatnonzero(self.keep)
        c = self.centres_bgr[kept]
        d2 = (x * x).sum(axis=1)[:, None] - 2.0 * (x @ c.T) + (c * c).sum(axis=1)
        return np.clip(np.rint(c[np.argmin(d2, axis=1)]), 0, 255).astype(np.uint8)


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


def mixed_clusters(
    centres_bgr: NDArray[np.float64], counts: NDArray[np.int64], lane: NDArray[np.bool_]
) -> NDArray[np.bool_]:
    """True for centroids inside the tube between the floor F and the tape T (step 2)."""
    mixed = np.zeros(len(centres_bgr), dtype=bool)
    if not lane.any() or lane.all():
        return mixed
    lanes, others = np.flatnonzero(lane), np.flatnonzero(~lane)
    t = centres_bgr[lanes[np.argmax(counts[lanes])]]
    f = centres_bgr[others[np.argmax(counts[others])]]
    d = t - f
    length2 = float(d @ d)
    if length2 < 1e-9:
        return mixed
    a = (centres_bgr - f) @ d / length2
    off = np.linalg.norm(f + a[:, None] * d - centres_bgr, axis=1) / np.sqrt(length2)
    mixed = (a > MIX_MARGIN) & (a < 1.0 - MIX_MARGIN) & (off < MIX_TUBE)
    return mixed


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
    keep = ~mixed_clusters(centres, counts, lane)
    return LanePalette(gains, centres, lane, keep)
