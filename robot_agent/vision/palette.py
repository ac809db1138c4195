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
   k ~ 0.5 lies inside the tube past half way, so the tube rule alone would
   call it tape: a shadowed half of the view would pass for a dark tape and
   turn the trace into it. A colour nearer the shade segment 0-F than the mix
   segment F-T is therefore a shade and is outside the tube.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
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
        object.__setattr__(self, "_length", math.sqrt(self._dd))  # np.linalg.norm's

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
class _Basis:
    """What ``LanePalette.classify_with_margin`` needs of the palette, set once per frame.

    Every distance it takes comes from the colour's |x|^2 and one product x @ q:
    |x - c|^2 = |x|^2 - 2 x.c + |c|^2 for each kept centroid c (lane ones first);
    for the tube (F, T, d = T - F, L = |d|), a = x.d / L^2 - F.d / L^2,
    |x - F|^2 = |x|^2 - 2 x.F + |F|^2, the distance from the segment's line
    sqrt(|x - F|^2 - a^2 L^2), and the distance from the floor's shades k F
    (k = x.F / |F|^2 clipped to [0, 1]) sqrt(k^2 |F|^2 - 2 k x.F + |x|^2).
    Both quantisation steps classify a few hundred colours, where the count of
    array operations, not their size, sets the cost.
    """

    q: NDArray[np.float64]  # (3, n_kept [+ 2]): -2 c per kept centroid [, d / L^2, -2 F]
    c2: NDArray[np.float64]  # (n_kept,) |c|^2
    n_lane: int  # the first n_lane kept centroids pass the HSV test
    n_kept: int
    a0: float = 0.0  # F.d / L^2
    ff: float = 0.0  # |F|^2
    dd: float = 0.0  # L^2
    length: float = 0.0  # L

    @classmethod
    def build(
        cls, centres: list[list[float]], lane: list[bool], keep: list[bool], axis: MixAxis | None
    ) -> _Basis:
        """From the palette as plain lists (eight colours: numpy calls would cost more)."""
        kept = [c for c, is_lane, k in zip(centres, lane, keep, strict=True) if k and is_lane]
        n_lane = len(kept)
        kept += [c for c, is_lane, k in zip(centres, lane, keep, strict=True) if k and not is_lane]
        c2 = np.array([c[0] * c[0] + c[1] * c[1] + c[2] * c[2] for c in kept])
        columns = [[-2.0 * v for v in c] for c in kept]
        if axis is None:
            return cls(np.array(list(zip(*columns, strict=True))), c2, n_lane, len(kept))
        f, t = axis.floor.tolist(), axis.tape.tolist()
        d = [tc - fc for tc, fc in zip(t, f, strict=True)]
        dd = d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
        ff = f[0] * f[0] + f[1] * f[1] + f[2] * f[2]
        a0 = (f[0] * d[0] + f[1] * d[1] + f[2] * d[2]) / dd
        columns += [[v / dd for v in d], [-2.0 * v for v in f]]
        q = np.array(list(zip(*columns, strict=True)))
        return cls(q, c2, n_lane, len(kept), a0, ff, dd, axis.length)


@dataclass(frozen=True, slots=True)
class LanePalette:
    """A quantisation's centroids prepared for one lane colour."""

    gains_bgr: NDArray[np.float64]  # (3,) white-balance gains
    centres_bgr: NDArray[np.float64]  # (k, 3) balanced centroid colours
    lane: NDArray[np.bool_]  # (k,) the HSV test of each balanced centroid
    keep: NDArray[np.bool_]  # (k,) False for dissolved mixed-pixel clusters
    axis: MixAxis | None  # floor-tape segment, None when no tape or no floor colour
    # set once: each frame classifies its colour bins and then its doubtful pixels
    _basis: _Basis = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        lists = self.centres_bgr.tolist(), self.lane.tolist(), self.keep.tolist()
        object.__setattr__(self, "_basis", _Basis.build(*lists, self.axis))

    def classify(self, colours_bgr: NDArray[Any]) -> NDArray[np.uint8]:
        """0/255 per raw colour: the HSV verdict of its nearest kept centroid."""
        return self._decide(np.asarray(colours_bgr).reshape(-1, 3) * self.gains_bgr, False)[0]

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
        verdict, margin = self._decide(np.asarray(colours_bgr).reshape(-1, 3) * self.gains_bgr)
        assert margin is not None
        return verdict, margin

    def _decide(
        self, x: Points, with_margin: bool = True
    ) -> tuple[NDArray[np.uint8], Points | None]:
        """``classify_with_margin`` of balanced colours x; the margin only if asked for."""
        b = self._basis
        if b.n_lane in (0, b.n_kept):  # one verdict for every colour, whatever it is
            verdict = np.full(len(x), 255 if b.n_lane else 0, np.uint8)
            return verdict, (np.full(len(x), np.inf) if with_margin else None)
        x2 = np.einsum("ij,ij->i", x, x)
        p = x @ b.q
        # nearest lane and nearest other centroid: min over each block of columns
        d = np.minimum.reduceat(p[:, : b.n_kept] + b.c2, [0, b.n_lane], axis=1)
        d += x2[:, None]
        np.sqrt(np.maximum(d, 0.0, out=d), out=d)
        nearest = d[:, 0] < d[:, 1]
        margin = np.abs(d[:, 0] - d[:, 1]) * 0.5 if with_margin else None  # both move
        if self.axis is None:
            return nearest.view(np.uint8) * np.uint8(255), margin
        return self._tube_rule(x2, p[:, b.n_kept], p[:, b.n_kept + 1], nearest, margin)

    def _tube_rule(
        self,
        x2: Points,
        xd: Points,
        m2xf: Points,
        nearest_lane: NDArray[np.bool_],
        nearest_margin: Points | None,
    ) -> tuple[NDArray[np.uint8], Points | None]:
        """Apply the tube rule and bound how far a colour may move without a new verdict.

        a and off change by at most |dx| / |T - F|. Inside the tube the verdict
        holds while a stays on its side of 1/2 and x stays inside; outside, while
        the nearest-centroid verdict holds and x stays outside. Where both rules
        agree, crossing the tube wall changes nothing: both rules holding suffices.
        Distances here are in colour units (``MixAxis``'s times |T - F|).
        """
        b = self._basis
        a = xd - b.a0
        half = np.abs(a - 0.5)  # times L: the distance from the half-way plane
        off = x2 + m2xf  # |x - F|^2 - a^2 L^2
        off += b.ff
        off -= b.dd * (a * a)
        np.sqrt(np.maximum(off, 0.0, out=off), out=off)
        k = np.clip(m2xf * (-0.5 / max(b.ff, 1e-9)), 0.0, 1.0)
        shade = k * b.ff + m2xf  # |k F - x|^2 = k (k |F|^2 - 2 x.F) + |x|^2
        shade *= k
        shade += x2
        np.sqrt(np.maximum(shade, 0.0, out=shade), out=shade)
        radius = MIX_TUBE * b.length
        # MixAxis.inside: MIX_MARGIN < a < 1 - MIX_MARGIN, i.e. |a - 1/2| < 1/2 - MIX_MARGIN
        tube = (half < 0.5 - MIX_MARGIN) & (off < radius) & (off < shade)
        by_tube = a >= 0.5
        verdict = np.where(tube, by_tube, nearest_lane).view(np.uint8) * np.uint8(255)
        if nearest_margin is None:
            return verdict, None
        # off - shade changes by up to twice |dx|: half of it is the distance
        wall = np.abs(half - (0.5 - MIX_MARGIN)) * b.length
        np.minimum(wall, np.abs(off - radius), out=wall)
        np.minimum(wall, np.abs(off - shade) * 0.5, out=wall)
        half *= b.length
        own = np.where(tube, np.minimum(half, wall), np.minimum(nearest_margin, wall))
        both = np.where(by_tube == nearest_lane, np.minimum(half, nearest_margin), 0.0)
        return verdict, np.maximum(own, both)

    def requantize(self, colours_bgr: NDArray[Any]) -> NDArray[np.uint8]:
        """The balanced colour each raw colour is quantised to (the image the paper's
        HSV step reads): its nearest kept centroid, or F or T inside the tube."""
        x = np.asarray(colours_bgr, np.float64).reshape(-1, 3) * self.gains_bgr
        kept = self.centres_bgr[self.keep]
        d2 = (x * x).sum(axis=1)[:, None] - 2.0 * (x @ kept.T) + (kept * kept).sum(axis=1)
        out = kept[np.argmin(d2, axis=1)]
        if self.axis is not None:
            a, off = self.axis.coordinates(x)
            tube = self.axis.inside(a, off, self.axis.shade_offset(x))
            ends = np.where((a >= 0.5)[:, None], self.axis.tape, self.axis.floor)
            out = np.where(tube[:, None], ends, out)
        return np.clip(np.rint(out), 0, 255).astype(np.uint8)


def saturation(palette_bgr: list[list[int]]) -> list[float]:
    """HSV saturation (0..255) of each colour: 255 (max - min) / max."""
    out = []
    for c in palette_bgr:
        top = max(c)
        out.append(255.0 * (top - min(c)) / top if top > 0 else 0.0)
    return out


def floor_gains(
    palette_bgr: list[list[int]],
    counts: list[int],
    floor_bgr: tuple[int, int, int],
    *,
    max_gain: float,
) -> list[float]:
    """Per-channel gains giving the floor centroid the map's tile chromaticity (step 1)."""
    pal = [[v + 1.0 for v in c] for c in palette_bgr]
    grey = [max(c) - min(c) <= 0.4 * max(c) for c in pal]  # saturation below ~100/255
    pool = counts
    if any(g and n > 0 for g, n in zip(grey, counts, strict=True)):
        pool = [n if g else -1 for g, n in zip(grey, counts, strict=True)]
    f = pal[pool.index(max(pool))]
    t = [v + 1.0 for v in floor_bgr]
    t_mean, f_mean = (t[0] + t[1] + t[2]) / 3.0, (f[0] + f[1] + f[2]) / 3.0
    gains = [(tc / t_mean) / (fc / f_mean) for tc, fc in zip(t, f, strict=True)]
    return [min(max(g, 1.0 / max_gain), max_gain) for g in gains]


def mix_axis(
    centres_bgr: Sequence[Sequence[float]], counts: list[int], lane: list[bool]
) -> tuple[MixAxis | None, int]:
    """The floor-tape segment: most populous lane centroid T, most populous other F."""
    if not any(lane) or all(lane):
        return None, -1
    lanes = [i for i, is_lane in enumerate(lane) if is_lane]
    others = [i for i, is_lane in enumerate(lane) if not is_lane]
    t_index = max(lanes, key=counts.__getitem__)  # the first of equals, like argmax
    f_index = max(others, key=counts.__getitem__)
    floor, tape = (
        np.array(centres_bgr[f_index], np.float64),
        np.array(centres_bgr[t_index], np.float64),
    )
    axis = MixAxis(floor, tape)
    return (axis if axis.length > 1e-6 else None), t_index


def _inside_tube(
    centres_bgr: Sequence[Sequence[float]], counts: list[int], axis: MixAxis | None, t_index: int
) -> list[bool]:
    """True for centroids inside the tube between the floor F and the tape T (step 2):
    ``MixAxis.inside`` of each, and fewer pixels than T."""
    if axis is None:
        return [False] * len(centres_bgr)
    (fb, fg, fr), (tb, tg, tr) = axis.floor.tolist(), axis.tape.tolist()
    db, dg, dr = tb - fb, tg - fg, tr - fr
    dd, ff = db * db + dg * dg + dr * dr, max(fb * fb + fg * fg + fr * fr, 1e-9)
    out = []
    for (xb, xg, xr), n in zip(centres_bgr, counts, strict=True):
        # edge pixels are fewer than the tape's own: a bigger cluster is a floor shade
        a = ((xb - fb) * db + (xg - fg) * dg + (xr - fr) * dr) / dd
        if not (MIX_MARGIN < a < 1.0 - MIX_MARGIN and n < counts[t_index]):
            out.append(False)
            continue
        vb, vg, vr = fb + a * db - xb, fg + a * dg - xg, fr + a * dr - xr
        off = math.sqrt(vb * vb + vg * vg + vr * vr) / axis.length
        k = min(max((xb * fb + xg * fg + xr * fr) / ff, 0.0), 1.0)
        vb, vg, vr = k * fb - xb, k * fg - xg, k * fr - xr
        shade = math.sqrt(vb * vb + vg * vg + vr * vr) / axis.length
        out.append(off < MIX_TUBE and off < shade)
    return out


def lane_palette(
    palette_bgr: NDArray[np.uint8],
    counts: NDArray[np.int64],
    color: LaneColor,
    *,
    floor_bgr: tuple[int, int, int] | None,
    max_gain: float,
) -> LanePalette:
    """Balance (unless ``floor_bgr`` is None), run the HSV test, dissolve mixed clusters.

    Plain floats for the k centroids (numpy calls on eight colours cost more than
    their arithmetic); np.rint and round() both round half to even.
    """
    raw, n = palette_bgr.tolist(), counts.tolist()
    gains = [1.0, 1.0, 1.0]
    if floor_bgr is not None:
        gains = floor_gains(raw, n, floor_bgr, max_gain=max_gain)
    balanced = [
        [min(max(round(v * g), 0), 255) for v, g in zip(c, gains, strict=True)] for c in raw
    ]
    flags = palette_lane_flags(np.array(balanced, np.uint8), color).tolist()
    # glare is (partly) clipped light: balancing it tints it, and a yellowish tint
    # passes for a yellow tape; a tape is saturated before balancing too
    s_min = color.s_min
    lane = [f > 0 and s >= s_min for f, s in zip(flags, saturation(raw), strict=True)]
    axis, t_index = mix_axis(balanced, n, lane)  # integer colours: exact as floats
    keep = [not inside for inside in _inside_tube(balanced, n, axis, t_index)]
    centres = np.array(balanced, np.float64)
    return LanePalette(np.array(gains), centres, np.array(lane), np.array(keep), axis)
