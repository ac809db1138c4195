"""Contacts on the shared floor: every step, every robot-side body against everything.

A collision is two footprints that overlap (``sim.footprints``) where at least one
is a robot or a chair a robot owns (the chair of its ride, waiting or towed):
what the fleet does to the floor. Bodies of one owner never collide (a robot and
the chair on its deck, a robot backing onto its ride's chair); people and parked
objects among themselves are not the fleet's business. A contact counts once,
from the step the shapes first touch until they part, as a ``Collision`` with
who, where and both speeds. A near miss is a pair coming closer than
``NEAR_MISS_M`` without touching while one of them moves, counted once per
approach with its smallest clearance.

Broad phase: one vectorised distance test between the centres of this world's
robot-side bodies and all bodies against the sum of their bounding radii plus
``NEAR_MISS_M``; the narrow phase runs on the few pairs left. ``local`` says
which bodies this world owns: a shard of a fleet sees the other shards' robots
and chairs as moving obstacles, and of a pair of two shards' bodies only the
shard owning the alphabetically first robot reports it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from protocol.geometry import wrap_angle
from sim.footprints import Footprint, clearance_m

NEAR_MISS_M = 0.3  # [m] closer than this without touching: a near miss
MOVING_MPS = 0.02  # [m/s] a body slower than this stands
DOCK_ALIGN_RAD = math.radians(25.0)  # a robot this well lined up with a chair docks to it
DOCK_LATERAL_M = 0.2  # [m] and this close to its centre line


def contact_kind(a: Footprint, b: Footprint) -> str:
    """'robot-robot', 'chair-person', 'object-robot' ...: the two kinds, sorted."""
    names = sorted("object" if k in ("bed", "cart") else k for k in (a.kind, b.kind))
    return "-".join(names)


@dataclass(frozen=True, slots=True)
class Collision:
    """Two bodies touched: who, where (midpoint of their centres), at what speeds."""

    t_s: float
    kind: str
    body_a: str
    body_b: str
    x_m: float
    y_m: float
    speed_a_mps: float
    speed_b_mps: float
    owner_a: str = ""
    owner_b: str = ""

    @property
    def reason(self) -> str:
        return (
            f"collision {self.kind}: {self.body_a} at {self.speed_a_mps:.2f} m/s and "
            f"{self.body_b} at {self.speed_b_mps:.2f} m/s at ({self.x_m:.2f}, {self.y_m:.2f})"
        )


@dataclass
class NearMiss:
    t_s: float
    kind: str
    body_a: str
    body_b: str
    clearance_m: float


@dataclass
class ContactLog:
    """What the monitor found so far."""

    collisions: list[Collision] = field(default_factory=list)
    near_misses: list[NearMiss] = field(default_factory=list)

    def by_kind(self) -> dict[str, int]:
        out: dict[str, int] = {}
        for c in self.collisions:
            out[c.kind] = out.get(c.kind, 0) + 1
        return out


def docking_contact(robot: Footprint, chair: Footprint) -> bool:
    """A robot under the front of a chair nobody else holds, lined up with it: docking
    (or a test's chair placed on a deck), not a collision."""
    if robot.kind != "robot" or chair.kind != "chair" or chair.owner not in ("", robot.body_id):
        return False
    c, s = math.cos(chair.yaw_rad), math.sin(chair.yaw_rad)
    dx, dy = robot.x_m - chair.x_m, robot.y_m - chair.y_m
    along, lateral = c * dx + s * dy, -s * dx + c * dy
    aligned = abs(wrap_angle(robot.yaw_rad - chair.yaw_rad)) < DOCK_ALIGN_RAD
    return aligned and abs(lateral) < DOCK_LATERAL_M and along > 0.0


def _robot_side(f: Footprint) -> bool:
    return f.kind == "robot" or (f.kind == "chair" and f.owner != "")


class ContactMonitor:
    """Checks one world's bodies every step and keeps a ``ContactLog``."""

    def __init__(self) -> None:
        self.log = ContactLog()
        self._touching: set[tuple[str, str]] = set()
        self._close: dict[tuple[str, str], NearMiss] = {}
        self.checks = 0

    def check(
        self, t_s: float, bodies: Sequence[Footprint], local: Sequence[bool]
    ) -> list[Collision]:
        """New collisions at ``t_s`` among ``bodies`` (``local[i]``: this world owns it)."""
        self.checks += 1
        n = len(bodies)
        movers = [i for i in range(n) if local[i] and _robot_side(bodies[i])]
        if not movers or n < 2:
            self._touching.clear()
            self._close.clear()
            return []
        xy = np.array([(f.x_m, f.y_m) for f in bodies])
        bound = np.array([f.bound_m for f in bodies])
        m = np.array(movers)
        d = np.hypot(xy[m, 0:1] - xy[None, :, 0], xy[m, 1:2] - xy[None, :, 1])
        rows, cols = np.nonzero(d < bound[m][:, None] + bound[None, :] + NEAR_MISS_M)
        touching: set[tuple[str, str]] = set()
        close: set[tuple[str, str]] = set()
        new: list[Collision] = []
        for r, j in zip(rows.tolist(), cols.tolist(), strict=True):
            i = movers[r]
            a, b = bodies[i], bodies[j]
            if i == j or not self._reports(a, b, local[j], i, j):
                continue
            key = (a.body_id, b.body_id) if a.body_id < b.body_id else (b.body_id, a.body_id)
            gap = clearance_m(a, b)
            if gap <= 0.0:
                touching.add(key)
                if key not in self._touching:
                    new.append(self._collision(t_s, a, b))
            elif gap < NEAR_MISS_M and max(a.speed_mps, b.speed_mps) > MOVING_MPS:
                close.add(key)
                miss = self._close.get(key)
                if miss is None:
                    miss = self._close[key] = NearMiss(t_s, contact_kind(a, b), key[0], key[1], gap)
                    self.log.near_misses.append(miss)
                miss.clearance_m = min(miss.clearance_m, gap)
        self._touching = touching
        self._close = {k: v for k, v in self._close.items() if k in close}
        self.log.collisions.extend(new)
        return new

    @staticmethod
    def _reports(a: Footprint, b: Footprint, b_local: bool, i: int, j: int) -> bool:
        """Whether this world reports the pair (a local robot-side body, b anything)."""
        if (a.owner and a.owner == b.owner) or docking_contact(a, b) or docking_contact(b, a):
            return False
        if b_local and _robot_side(b) and j < i:
            return False  # the pair is seen from b's row too: once
        if not b_local and _robot_side(b):
            return (a.owner or a.body_id) < (b.owner or b.body_id)  # the other shard's pair
        return True

    @staticmethod
    def _collision(t_s: float, a: Footprint, b: Footprint) -> Collision:
        return Collision(
            t_s,
            contact_kind(a, b),
            a.body_id,
            b.body_id,
            (a.x_m + b.x_m) / 2.0,
            (a.y_m + b.y_m) / 2.0,
            a.speed_mps,
            b.speed_mps,
            a.owner,
            b.owner,
        )
