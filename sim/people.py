"""People on the floor: walkers, lane crossers and people standing in doorways.

A small scenario model on the map's own geometry (there are no walls in the map,
so the tapes stand for the corridors): a **walker** walks along a lane's
corridor, 1.0-1.6 m to one side of the tape, at 0.8-1.4 m/s, and now and then
stops for a few seconds; a **crosser** walks to a point on a tape and crosses it
at right angles, waits on the far side, and crosses back; a **stander** stands in
a doorway beside a station (0.9 m off its tape) for minutes, then walks to
another one. Everything is drawn from a ``random.Random`` seeded by the scenario
seed and the person's index, so every shard of a fleet, given the same seed and
the same robots, moves the same people: they need no exchange.

People yield: a person whose next 0.5 m would come within ``YIELD_CLEARANCE_M``
of a robot or chair (``obstacles``: the bodies the caller says a person sees;
a shard passes the fleet's synchronised snapshot, the same in every shard) stands
until it is clear, and after ``GIVE_UP_S`` turns to its next leg. People decide
every ``DECIDE_DT_S`` and move in between.
"""

from __future__ import annotations

import math
import random
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from protocol.hospital_map import HospitalMap
from sim.footprints import PERSON_HEIGHT_M, PERSON_RADIUS_M, Footprint, clearance_m

WALK_SPEED_MPS = (0.8, 1.4)
SIDE_OFFSET_M = (1.0, 1.6)  # [m] a walker keeps this far to one side of the tape
DOORWAY_OFFSET_M = 0.9  # [m] a doorway stander stands this far off a station's tape
STOP_RATE_PER_S = 1.0 / 40.0  # a walker stops about once every 40 s
STOP_S = (2.0, 8.0)
CROSS_HALF_M = 2.0  # [m] a crosser starts and ends this far from the tape
CROSS_WAIT_S = (5.0, 25.0)
STAND_S = (60.0, 300.0)
LOOK_AHEAD_M = 0.5  # [m] a person checks this far ahead before stepping on
YIELD_CLEARANCE_M = 0.25  # [m] and will not come closer than this to a robot or chair
GIVE_UP_S = 4.0  # [s] blocked this long: take the next leg instead
DECIDE_DT_S = 0.05  # [s] a person's decisions (and positions) update at 20 Hz
EDGE_M = 0.4  # [m] people stay this far inside the floor's edge


@dataclass(frozen=True, slots=True)
class Leg:
    """Walk to (x, y) at ``speed_mps``, or stand still ``wait_s`` (speed 0)."""

    x_m: float
    y_m: float
    speed_mps: float = 0.0
    wait_s: float = 0.0


class Person:
    """One person: a behaviour, a position and the legs still to walk."""

    def __init__(self, person_id: str, behaviour: str, rng: random.Random, start: Leg) -> None:
        self.person_id = person_id
        self.behaviour = behaviour
        self.rng = rng
        self.x_m, self.y_m = start.x_m, start.y_m
        self.vx_mps = self.vy_mps = 0.0
        self.legs: list[Leg] = []
        self.waited_s = 0.0
        self.blocked_s = 0.0
        self.speed_mps = rng.uniform(*WALK_SPEED_MPS)

    def footprint(self) -> Footprint:
        return Footprint(
            self.person_id,
            "person",
            self.x_m,
            self.y_m,
            radius_m=PERSON_RADIUS_M,
            z1_m=PERSON_HEIGHT_M,
            vx_mps=self.vx_mps,
            vy_mps=self.vy_mps,
            owner=self.person_id,
        )


class Crowd:
    """``count`` people on ``hospital``'s floor, seeded by ``seed``."""

    def __init__(
        self, hospital: HospitalMap, count: int, *, seed: int, start_s: float = 0.0
    ) -> None:
        if count < 0:
            raise ValueError(f"people: {count} must be >= 0")
        self.hospital = hospital
        self.width_m, self.height_m = hospital.floor.size_m
        self._lanes = [np.asarray(lane.centreline, dtype=np.float64) for lane in hospital.lanes]
        self._doors = [self._doorway(s.pose.x, s.pose.y, s.pose.yaw_rad) for s in hospital.stations]
        self.people: list[Person] = []
        behaviours = ("walker", "walker", "walker", "crosser", "crosser", "stander")
        for i in range(count):
            rng = random.Random(f"people:{seed}:{i}")
            behaviour = behaviours[i % len(behaviours)] if count > 1 else "walker"
            start = self._first_leg(behaviour, rng)
            self.people.append(Person(f"person-{i + 1:02d}", behaviour, rng, start))
        self._due_s = start_s  # the people appear at this time of the world's clock

    # --- the scenario's legs -----------------------------------------------------------
    def _clip(self, x: float, y: float) -> tuple[float, float]:
        return (
            min(max(x, EDGE_M), self.width_m - EDGE_M),
            min(max(y, EDGE_M), self.height_m - EDGE_M),
        )

    def _doorway(self, x: float, y: float, yaw: float) -> tuple[float, float]:
        return self._clip(
            x - math.sin(yaw) * DOORWAY_OFFSET_M, y + math.cos(yaw) * DOORWAY_OFFSET_M
        )

    def _lane_point(self, rng: random.Random) -> tuple[np.ndarray, np.ndarray, int, int]:
        """A random lane, an index on it, the tape's unit direction and normal there."""
        k = rng.randrange(len(self._lanes))
        pts = self._lanes[k]
        i = rng.randrange(len(pts))
        j = min(i + 5, len(pts) - 1) if i + 5 < len(pts) else max(i - 5, 0)
        d = pts[j] - pts[i] if j > i else pts[i] - pts[j]
        d = d / max(float(np.linalg.norm(d)), 1e-9)
        return pts[i], np.array([-d[1], d[0]]), k, i

    def _first_leg(self, behaviour: str, rng: random.Random) -> Leg:
        if behaviour == "stander" and self._doors:
            return Leg(*rng.choice(self._doors))
        p, n, _, _ = self._lane_point(rng)
        side = rng.choice((-1.0, 1.0)) * rng.uniform(*SIDE_OFFSET_M)
        return Leg(*self._clip(float(p[0] + n[0] * side), float(p[1] + n[1] * side)))

    def _plan(self, person: Person) -> None:
        """The person's next few legs, by behaviour."""
        rng, v = person.rng, person.speed_mps
        if person.behaviour == "stander" and self._doors:
            door = rng.choice(self._doors)
            person.legs += [Leg(*door, speed_mps=v), Leg(*door, wait_s=rng.uniform(*STAND_S))]
        elif person.behaviour == "crosser":
            p, n, _, _ = self._lane_point(rng)
            a = self._clip(float(p[0] + n[0] * CROSS_HALF_M), float(p[1] + n[1] * CROSS_HALF_M))
            b = self._clip(float(p[0] - n[0] * CROSS_HALF_M), float(p[1] - n[1] * CROSS_HALF_M))
            wait = rng.uniform(*CROSS_WAIT_S)
            person.legs += [Leg(*a, speed_mps=v), Leg(*b, speed_mps=v), Leg(*b, wait_s=wait)]
        else:
            person.legs += self._walk_along(person)

    def _walk_along(self, person: Person) -> list[Leg]:
        """A stretch of a lane's corridor, beside the tape, one leg per metre."""
        rng, v = person.rng, person.speed_mps
        _, _, k, i = self._lane_point(rng)
        pts = self._lanes[k]
        step = rng.choice((-100, 100))  # centreline points are about 1 cm apart
        side = rng.choice((-1.0, 1.0)) * rng.uniform(*SIDE_OFFSET_M)
        legs: list[Leg] = []
        for _ in range(rng.randint(5, 20)):
            j = i + step
            if not 0 <= j < len(pts):
                break
            d = pts[j] - pts[i]
            d = d / max(float(np.linalg.norm(d)), 1e-9)
            q = pts[j] + np.array([-d[1], d[0]]) * side
            legs.append(Leg(*self._clip(float(q[0]), float(q[1])), speed_mps=v))
            if rng.random() < STOP_RATE_PER_S * 1.0 / v:
                legs.append(Leg(legs[-1].x_m, legs[-1].y_m, wait_s=rng.uniform(*STOP_S)))
            i = j
        return legs or [Leg(person.x_m, person.y_m, wait_s=rng.uniform(*STOP_S))]

    # --- time --------------------------------------------------------------------------
    def step(self, t_s: float, obstacles: Sequence[Footprint]) -> None:
        """Bring every person to time ``t_s`` (decisions at ``DECIDE_DT_S``)."""
        while self._due_s + DECIDE_DT_S <= t_s + 1e-9:
            self._due_s += DECIDE_DT_S
            for person in self.people:
                self._move(person, DECIDE_DT_S, obstacles)

    def _move(self, person: Person, dt: float, obstacles: Sequence[Footprint]) -> None:
        if not person.legs:
            self._plan(person)
        leg = person.legs[0]
        person.vx_mps = person.vy_mps = 0.0
        if leg.speed_mps <= 0.0:
            person.waited_s += dt
            if person.waited_s >= leg.wait_s:
                person.legs.pop(0)
                person.waited_s = 0.0
            return
        dx, dy = leg.x_m - person.x_m, leg.y_m - person.y_m
        dist = math.hypot(dx, dy)
        if dist < 1e-6:
            person.legs.pop(0)
            return
        ux, uy = dx / dist, dy / dist
        if self._blocked(person, ux, uy, obstacles):
            person.blocked_s += dt
            if person.blocked_s >= GIVE_UP_S:  # turn away: the leg is given up
                person.legs.pop(0)
                person.blocked_s = 0.0
            return
        person.blocked_s = 0.0
        move = min(dist, leg.speed_mps * dt)
        person.x_m += ux * move
        person.y_m += uy * move
        person.vx_mps, person.vy_mps = ux * leg.speed_mps, uy * leg.speed_mps
        if move >= dist - 1e-9:
            person.legs.pop(0)

    def _blocked(
        self, person: Person, ux: float, uy: float, obstacles: Sequence[Footprint]
    ) -> bool:
        reach = LOOK_AHEAD_M + PERSON_RADIUS_M + YIELD_CLEARANCE_M
        for ob in obstacles:
            far = reach + ob.bound_m
            if abs(ob.x_m - person.x_m) > far or abs(ob.y_m - person.y_m) > far:
                continue
            ahead = Footprint(
                person.person_id,
                "person",
                person.x_m + ux * LOOK_AHEAD_M,
                person.y_m + uy * LOOK_AHEAD_M,
                radius_m=PERSON_RADIUS_M,
            )
            gap = clearance_m(ahead, ob)
            # only a step that brings it closer: a person may always walk away from a robot
            if gap < YIELD_CLEARANCE_M and gap < clearance_m(person.footprint(), ob):
                return True
        return False

    def footprints(self) -> list[Footprint]:
        return [p.footprint() for p in self.people]
