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

import math
from dataclasses import dataclass
from typing import cast

import numpy as np
from numpy.typing import NDArray

Points = NDArray[np.float64]


@dataclass(frozen=True, slots=True)
class KMeansFit:
    centres: Points  # (k, 3)
    labels: NDArray[np.intp]  # (B,) nearest centre of each point
    d2: Points  # (B, k) squared distance of each point to each centre
    w: Points  # (B,) the points' weights

    @property
    def sse(self) -> float:
        """The weighted sum of squared errors (computed on demand: the pipeline never asks)."""
        return float((self.w * np.maximum(self.d2.min(axis=1), 0.0)).sum())


def assign(x: Points, centres: Points, x2: Points | None = None) -> tuple[NDArray[np.intp], Points]:
    """Nearest centre of each point and its squared distance.

    |x - c|^2 = |x|^2 - 2 x.c + |c|^2: a (B, 3) x (3, k) product instead of a
    (B, k, 3) temporary. ``x2``, the points' |x|^2, may be passed in when the
    same points are assigned repeatedly.
    """
    if x2 is None:
        x2 = np.einsum("ij,ij->i", x, x)
    d2 = _distances(x2[:, None], -2.0 * x, centres)
    labels = np.argmin(d2, axis=1)
    # the row minimum is the entry argmin picked
    return labels, np.maximum(d2.min(axis=1), 0.0)


def lloyd(x: Points, w: Points, centres: Points, *, max_iter: int, epsilon: float) -> KMeansFit:
    """Lloyd iterations until no centre moves more than ``epsilon`` or ``max_iter``.

    A centre left without points takes the point that contributes most to the
    error (OpenCV's rule for empty clusters, weighted).

    One ``bincount`` per step sums the weights and the three weighted channels
    of every cluster: label l of channel row r goes to bin r k + l, and each
    bin adds its points in the same order as a bincount of that row alone.
    A step whose labels equal the previous step's ends the iterations: the
    next step would rebuild the same centres (shift 0). A histogram has a few
    hundred points, so each step is a dozen small array operations, and the
    distances come from one product without broadcasts over the short k axis.
    """
    c = np.array(centres, dtype=np.float64)
    k = len(c)
    x2 = np.einsum("ij,ij->i", x, x)
    # e = |c|^2 - 2 x.c = |x - c|^2 - |x|^2: one product [-2 x, 1] @ [c, |c|^2]^T per
    # step, and the same nearest centre (|x|^2 is the same for every centre)
    xa = np.column_stack([-2.0 * x, np.ones(len(x))])
    ca = np.empty((k, 4))
    rows = np.concatenate([w, (x * w[:, None]).T.reshape(-1)])  # w, then w x per channel
    offsets = (np.arange(4) * k)[:, None]  # row r's bins start at r k
    bins = np.empty((4, len(x)), np.intp)
    e = _excess(xa, ca, c)
    labels = e.argmin(axis=1)
    for _ in range(max_iter):
        np.add(labels, offsets, out=bins)
        binned = np.bincount(bins.ravel(), weights=rows, minlength=4 * k)
        sums = cast(Points, binned).reshape(4, k)  # float: weighted
        mass = sums[0]
        filled = bool(mass.all())
        new = (sums[1:] / mass).T if filled else _refill(x, w, c, sums, e + x2[:, None])
        step = new - c
        shift = math.sqrt(float(np.einsum("ij,ij->i", step, step).max()))
        c = new
        e = _excess(xa, ca, c)
        previous, labels = labels, e.argmin(axis=1)
        if shift <= epsilon or (filled and np.array_equal(labels, previous)):
            break
    return KMeansFit(c, labels, e + x2[:, None], w)


def _excess(xa: Points, ca: Points, c: Points) -> Points:
    """|c|^2 - 2 x.c for every point and centre, (B, k); ``ca`` is the (k, 4) buffer."""
    ca[:, :3] = c
    ca[:, 3] = np.einsum("ij,ij->i", c, c)
    return xa @ ca.T


def _distances(x2: Points, m2x: Points, c: Points) -> Points:
    """|x - c|^2 = (|x|^2 - 2 x.c) + |c|^2 for every point and centre, (B, k)."""
    d2 = m2x @ c.T
    np.add(x2, d2, out=d2)
    d2 += np.einsum("ij,ij->i", c, c)
    return d2


def _refill(x: Points, w: Points, c: Points, sums: Points, d2: Points) -> Points:
    """New centres when some cluster is empty: each empty one takes the point of
    largest w d^2 (d to its current nearest centre), that point then counting as fitted."""
    mass = sums[0]
    new = c.copy()
    filled = mass > 0
    new[filled] = (sums[1:, filled] / mass[filled]).T
    nearest = np.maximum(d2.min(axis=1), 0.0)
    for empty in np.flatnonzero(~filled):
        far = int(np.argmax(w * nearest))
        new[empty] = x[far]
        nearest[far] = 0.0
    return new


GRAM_MAX_POINTS = 512  # seed candidates up to which one Gram matrix beats k - 1 passes


def maximin_seeds(x: Points, w: Points, k: int, *, min_weight: float) -> Points:
    """Deterministic seeds: the most populous colour, then each time the colour farthest
    from every seed so far (Gonzalez's farthest-point rule).

    Only points of weight >= ``min_weight`` may become seeds, so sensor-noise
    outliers do not take a cluster; every distinct colour in view (each tape,
    the floor, glare, shadow) does. No random restarts, so two implementations
    seeded from the same image converge to the same clusters.

    Up to ``GRAM_MAX_POINTS`` candidates the squared distances between all of
    them come first, |a - b|^2 = |a|^2 + |b|^2 - 2 a.b from one product, and each
    seed then costs a row minimum. On bin centres (multiples of 1/2 below 256)
    every term is an exact float, so the seeds are those of the direct sums.
    """
    eligible = np.flatnonzero(w >= min_weight)
    if len(eligible) == 0:
        eligible = np.arange(len(x))
    first = int(np.argmax(w[eligible]))
    candidates = x[eligible]
    if len(candidates) <= GRAM_MAX_POINTS:
        n2 = np.einsum("ij,ij->i", candidates, candidates)
        gram = candidates @ (-2.0 * candidates.T)
        gram += n2
        gram += n2[:, None]
        rows = [first]
        d2 = gram[first].copy()
        for _ in range(1, k):
            rows.append(int(np.argmax(d2)))
            np.minimum(d2, gram[rows[-1]], out=d2)
        return candidates[rows]
    seeds = [candidates[first]]
    d2 = ((candidates - candidates[first]) ** 2).sum(axis=1)
    for _ in range(1, k):
        nxt = int(np.argmax(d2))
        seeds.append(candidates[nxt])
        np.minimum(d2, ((candidates - candidates[nxt]) ** 2).sum(axis=1), out=d2)
    return np.array(seeds)
