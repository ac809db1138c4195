"""Rule ``tape-hues``: two tapes in view of each other whose colours the agent may mix up.

The agent follows a tape of nominal hue h_A by accepting every pixel whose hue lies
within h_A +- m (m = ``hue_margin_deg``, 16 deg). A second tape B in view is taken
for A when its hue as the camera sees it, under some lighting preset p and drift
corner k (``protocol.lighting.seen_hues_deg``), falls in that range. The clearance
(``protocol.lighting.hue_clearance``)

    c = min over (p, k) and both orders of  dist(h_B(p, k), h_A) - m

is therefore an error when c <= 0 and a warning when c < ``hue_warning_band_deg``.
Only tapes of different colour names that come within ``tapes_in_view_m`` of each
other are compared: two tapes never seen together cannot be confused.
"""

from __future__ import annotations

import itertools

import numpy as np

from protocol.geometry import near_distances
from protocol.hospital_map import HospitalMap, Lane
from protocol.lighting import HueClearance, hue_clearance, hue_deg
from routing.map_check.problems import CheckLimits, Problem, Where

PROBE_STEP = 5  # centreline samples (1 cm each) between the probes of the closest approach


def closest_approach(a: Lane, b: Lane, within_m: float) -> tuple[float, tuple[float, float]]:
    """(distance, point on ``a``) of the two centrelines' closest approach; inf beyond
    ``within_m``."""
    probes = a.centreline[::PROBE_STEP]
    lo, hi = b.centreline.min(axis=0) - within_m, b.centreline.max(axis=0) + within_m
    inside = np.all((probes >= lo) & (probes <= hi), axis=1)
    if not inside.any():
        return float("inf"), (0.0, 0.0)
    dist = np.full(len(probes), np.inf)
    dist[inside] = near_distances(probes[inside], b.centreline, within_m)
    i = int(np.argmin(dist))
    return float(dist[i]), (float(probes[i, 0]), float(probes[i, 1]))


def hue_problems(hospital: HospitalMap, limits: CheckLimits) -> list[Problem]:
    out = []
    for a, b in itertools.combinations(hospital.lanes, 2):
        if a.color == b.color:
            continue
        c = hue_clearance(a.rgb, b.rgb, limits.hue_margin_deg, limits.hue_drift_sigmas)
        if c.clearance_deg >= limits.hue_warning_band_deg:
            continue
        gap_m, point = closest_approach(a, b, limits.tapes_in_view_m)
        if gap_m > limits.tapes_in_view_m:
            continue
        out.append(_problem(a, b, c, gap_m, point, limits))
    return out


def _problem(
    a: Lane,
    b: Lane,
    c: HueClearance,
    gap_m: float,
    point: tuple[float, float],
    limits: CheckLimits,
) -> Problem:
    seen, taken = (a, b) if c.seen == 0 else (b, a)
    pair = (
        f"tapes {a.color} (lane {a.id!r}, hue {hue_deg(a.rgb):.1f} deg) and "
        f"{b.color} (lane {b.id!r}, hue {hue_deg(b.rgb):.1f} deg) come within "
        f"{gap_m:.2f} m of each other, in view together; under the {c.preset} lighting "
        f"{seen.color} shows hue {c.seen_hue_deg:.1f} deg"
    )
    band = f"+-{limits.hue_margin_deg:.0f} deg the agent takes as {taken.color}"
    where = Where(lanes=(a.id, b.id), point=point)
    if c.clearance_deg <= 0:
        message = f"{pair}, inside the {band}; choose colours further apart"
        return Problem("tape-hues", "error", where, message)
    message = (
        f"{pair}, only {c.clearance_deg:.1f} deg outside the {band} "
        f"(keep {limits.hue_warning_band_deg:.0f} deg clear)"
    )
    return Problem("tape-hues", "warning", where, message)
