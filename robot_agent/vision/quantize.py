"""K-means colour quantisation of the BEV image (paper Sec. 3.1.1, Algorithm 1 step 2).

Both implementations share k, the termination criteria and a deterministic
seeding computed from the frame itself (``seed_palette``: the most common
colour, then repeatedly the colour farthest from all seeds so far), so every
tape colour in view, the floor, glare and shadow each start with a cluster:

- ``ReferenceQuantizer``: plain ``cv2.kmeans`` over every BEV pixel of every
  frame, as the paper describes: the first attempt from the seeds
  (``KMEANS_USE_INITIAL_LABELS``), the other ``attempts - 1`` from k-means++
  (``KMEANS_PP_CENTERS``, seeded RNG), the most compact result wins. The
  correctness reference and the benchmark baseline.
- ``FastQuantizer``: the same seeds and Lloyd iterations run on the frame's
  colour histogram (each occupied 15-bit colour bin once: its centre colour,
  weighted by its pixel count, which is K-means over every pixel, each moved
  by at most 3.5 units per channel, at the cost of the distinct colours), then
  every pixel takes its bin's label through a lookup table.

Why not a pixel subsample with a warm start from the previous frame (tried
first): the tape's mixed edge pixels are ~5 % of a BEV and form a continuum of
colours. Equally good clusterings split that continuum differently, which
moves the mask edge by a fraction of a pixel on both sides of a 10-pixel tape;
a subsample, or a warm start that keeps tracking its own local optimum,
lands on a different split than the reference (measured mask IoU 0.94-0.97).
Starting both from the same seeds makes them converge to the same split.
"""

from __future__ import annotations

import functools
from dataclasses import dataclass
from typing import Any

import cv2
import numpy as np
from numpy.typing import NDArray

from robot_agent.vision.bev import UInt8Image
from robot_agent.vision.weighted_kmeans import KMeansFit, assign, lloyd, maximin_seeds


@dataclass(frozen=True, slots=True)
class KMeansSettings:
    """Parameters shared by both quantisers; defaults in ``VisionSettings``."""

    k: int = 8
    max_iter: int = 10  # the OpenCV colour-quantisation tutorial's criteria
    epsilon: float = 1.0  # [8-bit colour units] centroid motion that ends Lloyd iterations
    attempts: int = 10  # reference: seeded attempt + k-means++ attempts
    seed: int = 0  # reference: OpenCV RNG seed for the k-means++ attempts
    lut_bits: int = 5  # bits kept per channel in the colour histogram and lookup table
    seed_min_fraction: float = 0.001  # a colour needs this share of pixels to seed a cluster

    def criteria(self) -> tuple[int, int, float]:
        return (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, self.max_iter, self.epsilon)


@dataclass(frozen=True, slots=True)
class Quantized:
    """Centroid index per BEV pixel and the centroid colours (BGR)."""

    labels: NDArray[np.uint8]  # rows x cols
    palette_bgr: NDArray[np.uint8]  # k x 3
    counts: NDArray[np.int64]  # pixels per centroid (k)

    def image(self) -> UInt8Image:
        """The quantised BEV: each pixel replaced by its centroid colour."""
        return self.palette_bgr[self.labels]


@dataclass(frozen=True, slots=True)
class ColourHistogram:
    """The occupied colour bins of a frame: what K-means needs of its pixels."""

    index: NDArray[np.integer[Any]]  # (pixels,) bin of each pixel (``lut_index``)
    occupied: NDArray[np.intp]  # (B,) occupied bins
    colour_bgr: NDArray[np.float64]  # (B, 3) centre colour of each occupied bin
    count: NDArray[np.float64]  # (B,) pixels in each occupied bin


def lut_index(bev: UInt8Image, bits: int) -> NDArray[np.integer[Any]]:
    """Flat table index ``(b >> m) << 2n | (g >> m) << n | (r >> m)``, m = 8 - n.

    uint16 when the index fits (n <= 5): half the memory traffic of int32 for the
    histogram and the table lookups. For n = 5 that is OpenCV's 15-bit BGR555
    packing of the channels read in the other order (one vectorised pass).
    """
    if bits == 5:
        packed = cv2.cvtColor(bev, cv2.COLOR_RGB2BGR555)  # (rows, cols, 2) bytes
        return np.ascontiguousarray(packed).view(np.uint16).reshape(bev.shape[:2])
    dtype: type[np.uint16] | type[np.int32] = np.uint16 if 3 * bits <= 16 else np.int32
    q: NDArray[np.integer[Any]] = (bev >> (8 - bits)).astype(dtype)
    index = q[..., 0] << (2 * bits)
    index |= q[..., 1] << bits
    index |= q[..., 2]
    return index


@functools.lru_cache(maxsize=4)
def bin_centres(bits: int) -> NDArray[np.float64]:
    """(2^3n, 3) centre colour (b, g, r) of every bin: level 2^m l + (2^m - 1) / 2.

    Read-only and shared: a frame looks up the few hundred bins it occupies.
    """
    centres = _centres(np.arange(1 << (3 * bits)), bits)
    centres.flags.writeable = False
    return centres


def colour_histogram(bev: UInt8Image, bits: int) -> ColourHistogram:
    """Bin every pixel's colour: the occupied bins, their centres and pixel counts.

    A pixel is at most (2^(8 - bits) - 1) / 2 units per channel from its bin's
    centre (3.5 for 5 bits), well inside the spread of any colour cluster.
    """
    n_bins = 1 << (3 * bits)
    index = lut_index(bev, bits).reshape(-1)
    hist = np.bincount(index, minlength=n_bins)
    occupied = np.flatnonzero(hist > 0)
    centres = bin_centres(bits)[occupied] if bits <= 6 else _centres(occupied, bits)
    return ColourHistogram(index, occupied, centres, hist[occupied].astype(np.float64))


def _centres(occupied: NDArray[np.intp], bits: int) -> NDArray[np.float64]:
    """The centre colours of the given bins (``bin_centres`` looks them up for n <= 6;
    a table of the 2^21 bins of n = 7 would take 50 MB)."""
    mask, step = (1 << bits) - 1, 1 << (8 - bits)
    levels = np.column_stack(
        [(occupied >> (2 * bits)) & mask, (occupied >> bits) & mask, occupied & mask]
    )
    return levels * float(step) + (step - 1) / 2.0


def seed_palette(hist: ColourHistogram, settings: KMeansSettings) -> NDArray[np.float64]:
    """The k deterministic seeds both quantisers start from (``maximin_seeds``)."""
    pixels = float(hist.index.size)  # the counts' sum
    min_weight = max(2.0, settings.seed_min_fraction * pixels)
    return maximin_seeds(hist.colour_bgr, hist.count, settings.k, min_weight=min_weight)


def _palette(centres: NDArray[np.floating]) -> NDArray[np.uint8]:
    return np.clip(np.rint(centres), 0, 255).astype(np.uint8)


class ReferenceQuantizer:
    """Plain ``cv2.kmeans`` over every BEV pixel of every frame (the paper's method)."""

    def __init__(self, settings: KMeansSettings) -> None:
        self.settings = settings

    def quantize(self, bev: UInt8Image) -> Quantized:
        s = self.settings
        pixels = bev.reshape(-1, 3).astype(np.float32)
        seeds = seed_palette(colour_histogram(bev, s.lut_bits), s)
        initial, _ = assign(pixels.astype(np.float64), seeds)
        cv2.setRNGSeed(s.seed)  # identical frames give identical clusters
        _, labels, centres = cv2.kmeans(
            pixels,
            s.k,
            initial.astype(np.int32).reshape(-1, 1),
            s.criteria(),
            s.attempts,
            cv2.KMEANS_USE_INITIAL_LABELS | cv2.KMEANS_PP_CENTERS,
        )
        flat = np.asarray(labels, np.int32).reshape(-1)
        counts = np.bincount(flat, minlength=s.k).astype(np.int64)
        palette = _palette(np.asarray(centres, np.float32))
        return Quantized(flat.reshape(bev.shape[:2]).astype(np.uint8), palette, counts)


class FastQuantizer:
    """Seeded K-means on the colour histogram, every pixel assigned through a table.

    Stateless between frames apart from the table buffer: each frame starts from
    its own seeds, exactly like the reference's first attempt.
    """

    def __init__(self, settings: KMeansSettings) -> None:
        self.settings = settings
        self._lut: NDArray[np.uint8] = np.zeros(1 << (3 * settings.lut_bits), np.uint8)
        self.palette_bgr: NDArray[np.uint8] = np.zeros((settings.k, 3), np.uint8)
        self.counts = np.zeros(settings.k, np.int64)  # pixels per centroid, last fit
        self._fit: KMeansFit | None = None
        self.histogram: ColourHistogram | None = None  # the last fitted frame's colours

    def fit(self, bev: UInt8Image) -> NDArray[np.integer[Any]]:
        """Cluster ``bev``'s colours and relabel its bins; returns each pixel's bin."""
        s = self.settings
        hist = colour_histogram(bev, s.lut_bits)
        fit = lloyd(
            hist.colour_bgr,
            hist.count,
            seed_palette(hist, s),
            max_iter=s.max_iter,
            epsilon=s.epsilon,
        )
        self._lut[hist.occupied] = fit.labels
        self.histogram = hist
        self.palette_bgr = _palette(fit.centres)
        self.counts = np.bincount(fit.labels, weights=hist.count, minlength=s.k).astype(np.int64)
        self._fit = fit
        return hist.index

    @property
    def sse(self) -> float:
        """The last fit's sum of squared errors over all pixels (0 before any fit)."""
        return 0.0 if self._fit is None else self._fit.sse

    def quantize(self, bev: UInt8Image) -> Quantized:
        index = self.fit(bev)
        labels = np.take(self._lut, index).reshape(bev.shape[:2])
        return Quantized(labels, self.palette_bgr, self.counts)
