"""Where two lane centrelines come close: side-by-side stretches and junctions.

Pure numpy on (N, 2) centrelines sampled every ``LANE_SAMPLE_STEP_M`` (1 cm). A
*contact* is a maximal run of lane A's samples lying within ``within_m`` of lane
B. A short run is a junction (the lanes meet or cross); a long run is a
side-by-side stretch (parallel tapes, e.g. 0.10 m apart, sharing a corridor).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

import numpy as np

from protocol.geometry import FloatArray, near_distances, project_onto_polyline

SIDE_BY_SIDE_M = 0.15  # [m] centre-to-centre distance below which a robot can step across
MIN_STRETCH_M = 0.6  # [m] a contact longer than this is a shared stretch, shorter a junction
_PROBE_STRIDE = 2  # probe every 2nd sample of lane A (2 cm): plenty for 0.15 m contacts

ContactKind = Literal["junction", "stretch"]


@dataclass(frozen=True, slots=True)
class Contact:
    """One contact between lanes A and B, in each lane's arc length s (metres).

    ``a_start_s_m``..``a_end_s_m`` is the run on A; ``a_closest_s_m`` and
    ``b_closest_s_m`` are the feet of the closest approach; ``gap_m`` its
    centre-to-centre distance.
    """

    kind: ContactKind
    a_start_s_m: float
    a_end_s_m: float
    a_closest_s_m: float
    b_closest_s_m: float
    gap_m: float


def arc_lengths(points: FloatArray) -> FloatArray:
    """Cumulative arc length s_i = sum_{j<i} |p_{j+1} - p_j| of a polyline."""
    seg = np.linalg.norm(np.diff(points, axis=0), axis=1)
    return np.concatenate([[0.0], np.cumsum(seg)])


def _runs(mask: np.ndarray) -> list[tuple[int, int]]:
    """Inclusive index ranges of consecutive True values."""
    padded = np.concatenate([[False], mask, [False]]).astype(np.int8)
    edges = np.diff(padded)
    starts = np.nonzero(edges == 1)[0]
    ends = np.nonzero(edges == -1)[0] - 1
    return list(zip(starts.tolist(), ends.tolist(), strict=True))


def find_contacts(
    lane_a: FloatArray, lane_b: FloatArray, *, within_m: float = SIDE_BY_SIDE_M
) -> list[Contact]:
    """All contacts of lane A with lane B, ordered by s along A.

    Only A's samples inside B's bounding box (grown by ``within_m``) are probed,
    so lanes in different corridors cost almost nothing.
    """
    lo = lane_b.min(axis=0) - within_m
    hi = lane_b.max(axis=0) + within_m
    probe_idx = np.arange(0, len(lane_a), _PROBE_STRIDE)
    if probe_idx[-1] != len(lane_a) - 1:
        probe_idx = np.append(probe_idx, len(lane_a) - 1)
    probes = lane_a[probe_idx]
    inside = np.all((probes >= lo) & (probes <= hi), axis=1)
    if not inside.any():
        return []
    dist = np.full(len(probes), np.inf)
    dist[inside] = near_distances(probes[inside], lane_b, within_m)
    s_a = arc_lengths(lane_a)[probe_idx]
    contacts = []
    for first, last in _runs(dist <= within_m):
        best = first + int(np.argmin(dist[first : last + 1]))
        _, s_b, _ = project_onto_polyline(lane_b, probes[best])
        length = float(s_a[last] - s_a[first])
        contacts.append(
            Contact(
                kind="stretch" if length >= MIN_STRETCH_M else "junction",
                a_start_s_m=float(s_a[first]),
                a_end_s_m=float(s_a[last]),
                a_closest_s_m=float(s_a[best]),
                b_closest_s_m=s_b,
                gap_m=float(dist[best]),
            )
        )
    return contacts


def point_at(points: FloatArray, s_along: FloatArray, s_m: float) -> FloatArray:
    """The polyline point at arc length ``s_m`` (linear between samples)."""
    s = float(np.clip(s_m, 0.0, s_along[-1]))
    return np.array([np.interp(s, s_along, points[:, 0]), np.interp(s, s_along, points[:, 1])])


def heading_at_s(points: FloatArray, s_along: FloatArray, s_m: float) -> float:
    """Tangent direction (rad) of the polyline at arc length ``s_m``."""
    i = int(np.clip(np.searchsorted(s_along, s_m, side="right") - 1, 0, len(points) - 2))
    d = points[i + 1] - points[i]
    return float(np.arctan2(d[1], d[0]))
