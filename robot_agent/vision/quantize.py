"""K-means colour quantisation of the BEV image (paper Sec. 3.1.1, Algorithm 1 step 2).

Two implementations with one interface (``quantize(bev) -> Quantized``):

- ``ReferenceQuantizer``: the paper's method as written, plain ``cv2.kmeans``
  over every BEV pixel of every frame (k++ seeding, fixed attempts and
  termination criteria, seeded RNG). The correctness reference and the
  benchmark baseline.
- ``FastQuantizer``: the same k and the same nearest-centroid rule, made cheap:
  the centroids are fitted on a pixel subsample, warm-started from the previous
  frame, and every pixel is assigned through a colour lookup table (each
  channel cut to ``lut_bits`` bits, 2^(3 bits) entries, each holding the nearest
  centroid of its bin centre), rebuilt only when a centroid moves.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np
from numpy.typing import NDArray

from robot_agent.vision.bev import UInt8Image


@dataclass(frozen=True, slots=True)
class KMeansSettings:
    """Parameters shared by both quantisers; defaults in ``VisionSettings``."""

    k: int = 8
    max_iter: int = 10  # the OpenCV colour-quantisation tutorial's criteria
    epsilon: float = 1.0  # [8-bit colour units] centroid motion that ends Lloyd iterations
    attempts: int = 10
    seed: int = 0
    subsample: int = 8  # fast: fit on every n-th pixel
    warm_iter: int = 3  # fast: Lloyd iterations per frame from the previous centroids
    refit_ratio: float = 1.5  # fast: full re-fit when the warm fit's error grows by this factor
    refit_attempts: int = 3  # fast: attempts of a re-fit (the first from the warm start)
    lut_bits: int = 5  # fast: bits kept per channel in the lookup table
    lut_tolerance: float = 2.0  # [8-bit colour units] centroid move that rebuilds the table

    def criteria(self, max_iter: int) -> tuple[int, int, float]:
        return (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, max_iter, self.epsilon)


@dataclass(frozen=True, slots=True)
class Quantized:
    """Centroid index per BEV pixel and the centroid colours (BGR)."""

    labels: NDArray[np.uint8]  # rows x cols
    palette_bgr: NDArray[np.uint8]  # k x 3

    def image(self) -> UInt8Image:
        """The quantised BEV: each pixel replaced by its centroid colour."""
        return self.palette_bgr[self.labels]


def _pixels(bev: UInt8Image) -> NDArray[np.float32]:
    return bev.reshape(-1, 3).astype(np.float32)


def _palette(centres: NDArray[np.float32]) -> NDArray[np.uint8]:
    return np.clip(np.rint(centres), 0, 255).astype(np.uint8)


class ReferenceQuantizer:
    """Plain ``cv2.kmeans`` over every BEV pixel of every frame (the paper's method)."""

    def __init__(self, settings: KMeansSettings) -> None:
        self.settings = settings

    def quantize(self, bev: UInt8Image) -> Quantized:
        s = self.settings
        cv2.setRNGSeed(s.seed)  # identical frames give identical clusters
        _, labels, centres = cv2.kmeans(
            _pixels(bev), s.k, None, s.criteria(s.max_iter), s.attempts, cv2.KMEANS_PP_CENTERS
        )
        labels_2d = np.asarray(labels, np.int32).reshape(bev.shape[:2]).astype(np.uint8)
        return Quantized(labels_2d, _palette(np.asarray(centres, np.float32)))


def nearest_centroid(
    points: NDArray[np.float32], centres: NDArray[np.float32]
) -> tuple[NDArray[np.int32], float]:
    """Index of the nearest centre of each point, and the mean squared distance.

    ||p - c||^2 = ||p||^2 - 2 p.c + ||c||^2: one matrix product, no (N, k, 3) temporary.
    """
    d2 = (
        (points * points).sum(axis=1, keepdims=True)
        - 2.0 * points @ centres.T
        + (centres * centres).sum(axis=1)
    )
    idx = np.argmin(d2, axis=1).astype(np.int32)
    err = float(np.maximum(d2[np.arange(len(points)), idx], 0.0).mean())
    return idx, err


def lut_bin_centres(bits: int) -> NDArray[np.float32]:
    """BGR colour at the centre of every lookup-table bin, in ``lut_index`` order."""
    step = 1 << (8 - bits)
    levels = (np.arange(1 << bits, dtype=np.float32) * step) + (step - 1) / 2.0
    b, g, r = np.meshgrid(levels, levels, levels, indexing="ij")
    return np.column_stack([b.ravel(), g.ravel(), r.ravel()])


def lut_index(bev: UInt8Image, bits: int) -> NDArray[np.int32]:
    """Flat table index ``(b >> m) << 2n | (g >> m) << n | (r >> m)``, m = 8 - n."""
    shift = 8 - bits
    q = (bev >> shift).astype(np.int32)
    return (q[..., 0] << (2 * bits)) | (q[..., 1] << bits) | q[..., 2]


class FastQuantizer:
    """Subsampled, warm-started K-means with lookup-table assignment.

    State: the current centroids, the table and the centroids it was built
    from, and the squared error of the last full fit (to notice when the warm
    start has drifted into a poor local minimum, e.g. a new colour entering).
    """

    def __init__(self, settings: KMeansSettings) -> None:
        self.settings = settings
        self._bins = lut_bin_centres(settings.lut_bits)
        self._centres: NDArray[np.float32] | None = None
        self._lut_centres: NDArray[np.float32] | None = None
        self._lut: NDArray[np.uint8] = np.zeros(len(self._bins), np.uint8)
        self._fit_error = np.inf
        self.lut_version = 0  # bumps on every table rebuild; callers cache derived tables on it
        self.full_fits = 0

    def reset(self) -> None:
        self._centres = None
        self._lut_centres = None
        self._fit_error = np.inf

    @property
    def lut(self) -> NDArray[np.uint8]:
        """Bin -> centroid index (read-only view; rebuilt by ``fit``)."""
        return self._lut

    @property
    def palette_bgr(self) -> NDArray[np.uint8]:
        if self._lut_centres is None:
            raise RuntimeError("FastQuantizer.palette_bgr before the first fit")
        return _palette(self._lut_centres)

    def fit(self, bev: UInt8Image) -> None:
        """Update the centroids from a subsample of ``bev`` and the table if they moved."""
        sub = _pixels(bev)[:: self.settings.subsample]
        if self._centres is None:
            self._centres = self._full_fit(sub, None)
        else:
            self._centres = self._warm_fit(sub, self._centres)
        self._refresh_lut(self._centres)

    def quantize(self, bev: UInt8Image) -> Quantized:
        self.fit(bev)
        labels = self._lut[lut_index(bev, self.settings.lut_bits)]
        return Quantized(labels, self.palette_bgr)

    def _full_fit(
        self, sub: NDArray[np.float32], warm_labels: NDArray[np.int32] | None
    ) -> NDArray[np.float32]:
        s = self.settings
        cv2.setRNGSeed(s.seed)
        flags = cv2.KMEANS_PP_CENTERS
        attempts = s.attempts
        if warm_labels is not None:  # first attempt from the warm start, the rest k++
            flags |= cv2.KMEANS_USE_INITIAL_LABELS
            attempts = s.refit_attempts
        compactness, _, centres = cv2.kmeans(
            sub, s.k, warm_labels, s.criteria(s.max_iter), attempts, flags
        )
        self._fit_error = compactness / len(sub)
        self.full_fits += 1
        return np.asarray(centres, np.float32)

    def _warm_fit(
        self, sub: NDArray[np.float32], centres: NDArray[np.float32]
    ) -> NDArray[np.float32]:
        s = self.settings
        labels, _ = nearest_centroid(sub, centres)
        compactness, labels_out, new = cv2.kmeans(
            sub,
            s.k,
            labels.reshape(-1, 1),
            s.criteria(s.warm_iter),
            1,
            cv2.KMEANS_USE_INITIAL_LABELS,
        )
        err = compactness / len(sub)
        if err > s.refit_ratio * self._fit_error:
            return self._full_fit(sub, np.asarray(labels_out, np.int32))
        # follow slow lighting changes without forgetting the last full fit's quality
        self._fit_error = min(self._fit_error, err) if np.isfinite(self._fit_error) else err
        return np.asarray(new, np.float32)

    def _refresh_lut(self, centres: NDArray[np.float32]) -> None:
        if self._lut_centres is not None:
            moved = float(np.abs(centres - self._lut_centres).max())
            if moved <= self.settings.lut_tolerance:
                return
        self._lut = nearest_centroid(self._bins, centres)[0].astype(np.uint8)
        self._lut_centres = centres.copy()
        self.lut_version += 1
