"""K-means on weighted points: Lloyd's algorithm and k-means++ seeding (pure numpy).

The fast quantiser clusters a colour histogram: each occupied bin is one point
x_b (its centre colour) with weight w_b (its pixel count). The objective is
the pixels' sum of squared errors with each pixel moved to its bin centre,

    SSE = sum_b w_b min_j |x_b - c_j|^2,

and each Lloyd step sets c_j = sum_{b in j} w_b x_b / sum_{b in j} w_b, which is
the mean of those pixels: K-means over every pixel, computed per distinct
colour bin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

Points = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class KMeansFit:
    centres: Points  # (k, 3)
    labels: NDArray[np.intp]  # (B,) nearest centre of each point
    sse: float


def assign(x: Points, centres: Points) -> tuple[NDArray[np.intp], Points]:
    """Nearest centre of each point and its squared distance.

    |x - c|^2 = |x|^2 - 2 x.c + |c|^2: a (B, 3) x (3, k) product instead of a
    (B, k, 3) temporary.
    """
    d2 = (x * x).sum(axis=1)[:, None] - 2.0 * (x @ centres.T) + (centres * centres).sum(axis=1)
    labels = np.argmin(d2, axis=1)
    return labels, np.maximum(d2[np.arange(len(x)), labels], 0.0)


def lloyd(x: Points, w: Points, centres: Points, *, max_iter: int, epsilon: float) -> KMeansFit:
    """Lloyd iterations until no centre moves more than ``epsilon`` or ``max_iter``.

    A centre left without points takes the point that contributes most to the
    error (OpenCV's rule for empty clusters, weighted).
    """
    c = np.array(centres, dtype=np.float64)
    k = len(c)
    wx = (x * w[:, None]).T.copy()  # (3, B) rows for bincount
    labels, d2 = assign(x, c)
    for _ in range(max_iter):
        mass = np.bincount(labels, weights=w, minlength=k)
        new = c.copy()
        filled = mass > 0
        for ch in range(3):
            sums = np.bincount(labels, weights=wx[ch], minlength=k)
            new[filled, ch] = sums[filled] / mass[filled]
        for empty in np.flatnonzero(~filled):
            far = int(np.argmax(w * d2))
            new[empty] = x[far]
            d2[far] = 0.0
        shift = float(np.sqrt(((new - c) ** 2).sum(axis=1)).max())
        c = new
        labels, d2 = assign(x, c)
        if shift <= epsilon:
            break
    return KMeansFit(c, labels, float((w * d2).sum()))


def maximin_seeds(x: Points, w: Points, k: int, *, min_weight: float) -> Points:
    """Deterministic seeds: the most populous colour, then each time the colour farthest
    from every seed so far (Gonzalez's farthest-point rule).

    Only points of weight >= ``min_weight`` may become seeds, so sensor-noise
    outliers do not take a cluster; every distinct colour in view (each tape,
    the floor, glare, shadow) does. No random restarts, so two implementations
    seeded from the same image converge to the same clusters.
    """
    eligible = np.flatnonzero(w >= min_weight)
    if len(eligible) == 0:
        eligible = np.arange(len(x))
    first = int(eligible[np.argmax(w[eligible])])
    seeds = [x[first]]
    d2 = ((x[eligible] - x[first]) ** 2).sum(axis=1)
    for _ in range(1, k):
        nxt = int(np.argmax(d2))
        seeds.append(x[eligible[nxt]])
        d2 = np.minimum(d2, ((x[eligible] - x[eligible[nxt]]) ** 2).sum(axis=1))
    return np.array(seeds)
