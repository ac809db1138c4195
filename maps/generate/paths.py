"""Geometry of generated tapes: sampled centrelines, straight runs, turns, room runs.

Pure functions on ``maps.tools.mapgen.V`` vertex lists in metres; headings in
radians counter-clockwise from +x.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from maps.generate.plan import Room
from maps.tools.mapgen import V
from protocol.geometry import FloatArray, fillet_polyline
from protocol.hospital_map import LANE_SAMPLE_STEP_M
from protocol.robot import TOW_ARC_RADIUS_GOAL_M

ARC_RADIUS_M = (TOW_ARC_RADIUS_GOAL_M, 3.0)  # [m] taped arcs, issue 13's range
TURN_DEG = (45.0, 135.0)  # [deg] taped corners turn this much, either way
ROOM_MARGIN_M = 0.7  # [m] a tape inside a room keeps this far from its walls
END_CLEARANCE_M = 1.4  # [m] room beyond a dead end: a chair behind a pickup, a tag ahead
DOOR_RUN_M = (1.3, 2.2)  # [m] straight tape past the door before the first turn in a room
STRAIGHT_TOLERANCE_M = 0.005  # [m] tape within this of a line counts as straight
STRAIGHT_ON_SHARE = 0.3  # room runs that go straight on from the door


def unit(heading_rad: float) -> FloatArray:
    return np.array([math.cos(heading_rad), math.sin(heading_rad)])


def centreline(path: Sequence[V]) -> FloatArray:
    """The tape centre every ``LANE_SAMPLE_STEP_M``, as ``Lane.centreline`` samples it."""
    pts = np.array([[v.x, v.y] for v in path], dtype=np.float64)
    return fillet_polyline(pts, [v.r for v in path], LANE_SAMPLE_STEP_M)


def arc_lengths(points: FloatArray) -> FloatArray:
    return np.concatenate([[0.0], np.cumsum(np.hypot(*np.diff(points, axis=0).T))])


def straight_length(
    points: FloatArray, s: FloatArray, i: int, direction: int, line: FloatArray | None = None
) -> float:
    """Straight tape from sample ``i`` along ``direction`` (+1: increasing s), in metres:
    up to the first sample more than ``STRAIGHT_TOLERANCE_M`` off the line through
    sample i along ``line`` (default: the tangent towards ``direction``)."""
    j = min(max(i + direction, 0), len(points) - 1)
    if j == i:
        return 0.0
    d = (points[j] - points[i]) if line is None else line
    d = d / np.linalg.norm(d)
    ahead = points[i::direction] if direction > 0 else points[i::-1]
    off = np.abs((ahead - points[i]) @ np.array([-d[1], d[0]])) > STRAIGHT_TOLERANCE_M
    k = int(np.argmax(off)) if off.any() else len(ahead) - 1
    return float(abs(s[i + direction * k] - s[i]))


def polyline_distance(polyline: FloatArray, points: FloatArray) -> float:
    """Smallest distance from any of ``points`` (N, 2) to the polyline (M, 2)."""
    best = math.inf
    for a, b in itertools.pairwise(polyline):
        ab = b - a
        t = np.clip(((points - a) @ ab) / max(float(ab @ ab), 1e-18), 0.0, 1.0)
        best = min(best, float(np.hypot(*(a + t[:, None] * ab - points).T).min()))
    return best


def corner_radius(rng: np.random.Generator, turn: float, room_m: float) -> float | None:
    """A sharp corner (None) or, half the time, an arc whose tangent length fits
    ``room_m``. The radius is log-uniform over ``ARC_RADIUS_M``: as many arcs from 0.4
    to 0.8 m as from 1.5 to 3 m, the tight ones being what the agent must learn."""
    if rng.random() < 0.5:
        return None
    fit = room_m / math.tan(abs(turn) / 2.0)
    r = math.exp(float(rng.uniform(*np.log(ARC_RADIUS_M))))
    r = round(min(r, fit), 2)
    return r if r >= ARC_RADIUS_M[0] else None


@dataclass(frozen=True, slots=True)
class RoomRun:
    """The tape inside a room after its door: its vertices, and the tangent length its
    corner's arc takes from the segment through the door (0: sharp, or no corner)."""

    vertices: list[V]
    tangent_m: float = 0.0  # what its corner's arc takes from the segment through the door


def room_run(
    door: FloatArray, heading: float, room: Room, need_m: float, rng: np.random.Generator
) -> RoomRun | None:
    """Vertices after the door crossing ``door`` (heading into the room): a corner of
    45..135 deg either way (sharp or an arc), or none, then a straight of at least
    ``need_m`` ending ``END_CLEARANCE_M`` clear of the room's walls; None if none fits."""
    for _ in range(16):
        d_in = float(rng.uniform(*DOOR_RUN_M))
        length = float(rng.uniform(need_m, need_m + 2.5))
        if rng.random() < STRAIGHT_ON_SHARE:
            psi = heading
            end = door + (d_in + length) * unit(heading)
            run = RoomRun([V(float(end[0]), float(end[1]))])
        else:
            turn = math.radians(float(rng.uniform(*TURN_DEG))) * float(rng.choice([-1.0, 1.0]))
            psi = heading + turn
            q = door + d_in * unit(heading)
            r = corner_radius(rng, turn, d_in - 0.2)
            t = 0.0 if r is None else r * math.tan(abs(turn) / 2.0)
            end = q + (t + length) * unit(psi)
            corner = [V(float(q[0]), float(q[1]), r), V(float(end[0]), float(end[1]))]
            run = RoomRun(corner, t)
        if _inside(run, door, room, psi):
            return run
    return None


def _inside(run: RoomRun, door: FloatArray, room: Room, final_heading: float) -> bool:
    pts = centreline([V(float(door[0]), float(door[1])), *run.vertices])
    past_door = pts[np.hypot(*(pts - door).T) >= ROOM_MARGIN_M + 0.2]
    if not all(room.contains(float(x), float(y), ROOM_MARGIN_M) for x, y in past_door[::10]):
        return False
    beyond = pts[-1] + END_CLEARANCE_M * unit(final_heading)
    return room.contains(float(beyond[0]), float(beyond[1]), 0.0)
