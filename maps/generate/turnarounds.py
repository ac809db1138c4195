"""Where a generated floor has room to turn a towed chair round: candidate turn-around sites.

A department whose trunk tape leaves the bundle (a T-junction) is entered only by
towing along the bundle away from the lobby and through the tape's corner. A ward
farther down the corridor sends its rides back along the bundle towards the lobby,
so they pass that corner going the wrong way and would have to turn the chair round
on a tape. A facilities team marks a turn-around area on the way: on the
department's own tape, ``SITE_LEAD_M`` before the stretch where it leaves the bundle
(midway to the previous corner or meeting point, ``EVENT_GAP_M`` apart), where the
ride steps across onto it, turns round and tows on through the corner.

These are candidates, in the plan's canonical frame; whether a floor needs one, and
which, is the towing search's to say (``generate_map``'s ``orient``). Each is on
straight tape, on the floor and clear of every wall by its radius, the minimum the
map format allows: the corridor's walls stand at least 1.6 m from its centre line,
so a disc on the bundle always fits.
"""

from __future__ import annotations

import numpy as np

from maps.generate.paths import arc_lengths, centreline, polyline_distance, straight_length
from maps.generate.tapes import EVENT_GAP_M, Layout, Tape, slot_offset
from protocol.geometry import FloatArray
from protocol.hospital_map import TURNAROUND_MIN_RADIUS_M

TURNAROUND_RADIUS_M = TURNAROUND_MIN_RADIUS_M  # [m] the disc marked: the room the catalog needs
SITE_LEAD_M = EVENT_GAP_M / 2  # [m] a site's centre before the stretch where its tape leaves
SITE_STRAIGHT_M = 0.7  # [m] straight tape on either side of a site, to pick the tape up again
WALL_HALF_THICKNESS_M = 0.075  # [m] the generated walls are 0.15 m thick
ON_TAPE_M = 0.005  # [m] a site's centre lies this close to its tape's centreline


def turnaround_sites(layout: Layout, walls: list[list[tuple[float, float]]]) -> list[FloatArray]:
    """Candidate centres (canonical frame), one per trunk tape into a department that has
    room for one, in corridor order."""
    out = []
    trunks = [t for t in layout.tapes if t.trunk and layout.rooms[t.room].role == "department"]
    for tape in sorted(trunks, key=lambda t: t.span[0]):
        y = layout.plan.yc + slot_offset(tape.slot, layout.bundle_size)
        centre = np.array([tape.span[0] - SITE_LEAD_M, y])
        if _on_straight_tape(tape, centre) and _fits(layout, walls, centre):
            out.append(centre)
    return out


def _on_straight_tape(tape: Tape, centre: FloatArray) -> bool:
    pts = centreline(tape.path)
    gaps = np.hypot(*(pts - centre).T)
    k = int(np.argmin(gaps))
    if gaps[k] > ON_TAPE_M:
        return False  # the tape is still in the lobby's corner there
    s = arc_lengths(pts)
    return min(straight_length(pts, s, k, +1), straight_length(pts, s, k, -1)) >= SITE_STRAIGHT_M


def _fits(layout: Layout, walls: list[list[tuple[float, float]]], centre: FloatArray) -> bool:
    """The disc lies on the floor and no wall (centreline less half its thickness)
    comes inside it, as ``parse_map`` requires, with 1 cm to spare for rounding."""
    r = TURNAROUND_RADIUS_M + 0.01
    lx, ly = layout.plan.size_m
    if not (r <= centre[0] <= lx - r and r <= centre[1] <= ly - r):
        return False
    return all(
        polyline_distance(np.array(wall), centre[None, :]) - WALL_HALF_THICKNESS_M >= r
        for wall in walls
    )
