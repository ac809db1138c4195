"""Everything on the shared floor besides the world's own robots: people, parked objects,
the other shards' robots and chairs, and the contact monitor that checks them all.

``World`` owns one ``FloorBodies`` and calls ``step`` after moving its robots. The
bodies it lists are the world's robots and chairs (``local``), its people and parked
objects (the same in every shard: scenario-seeded), and, when the world is one shard
of a fleet, the ``RemoteBodies`` the others published at the last lockstep barrier
(``harness.fleet.exchange``), extrapolated to now at their speeds.

A scheduled bed or cart is parked at its time only if its spot is clear (nothing
within ``PARK_CLEAR_M`` of its footprint: a porter does not park a bed on a robot,
a chair or a person); else as soon as it is, and it is still taken away at its
scheduled time. Shards decide from the fleet's synchronised snapshot, so every
shard parks it at the same moment.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Protocol

from protocol.hospital_map import HospitalMap
from protocol.robot import WheelchairModel
from sim.contacts import Collision, ContactMonitor
from sim.footprints import Footprint, clearance_m
from sim.parked import ParkedObject, parked_schedule
from sim.people import Crowd

VIEW_RANGE_M = 4.5  # [m] bodies farther than this from a robot are not cast for depth
CAMERA_REACH_M = 2.0  # [m] nor drawn: the colour camera's top row meets the floor at 1.4 m
PARK_CLEAR_M = 0.3  # [m] a scheduled object waits until its spot is this clear


@dataclass(frozen=True, slots=True)
class RemoteChair:
    """Another shard's chair as a depth camera sees it: catalog geometry at a pose."""

    pose: tuple[float, float, float]
    true_model: WheelchairModel


class RemoteBodies(Protocol):
    """The other shards' robots and chairs (a fleet's exchange), in this shard's world."""

    def footprints(self, t_s: float) -> list[Footprint]:
        """Their robots and chairs at ``t_s`` (extrapolated from the last exchange)."""
        ...

    def chairs(self, t_s: float) -> list[RemoteChair]:
        """Their chairs, for the depth camera's solids."""
        ...

    def snapshot(self) -> list[Footprint]:
        """Every robot and chair of the fleet (this shard's too) at the last exchange:
        what people yield to, the same in every shard."""
        ...


class FloorBodies:
    """People, parked objects and remote bodies on one world's floor, and its contacts."""

    def __init__(self, hospital: HospitalMap) -> None:
        self.hospital = hospital
        self.crowd: Crowd | None = None
        self.parked: list[ParkedObject] = []
        self.remote: RemoteBodies | None = None
        self.contacts = ContactMonitor()
        self.chair_owner: dict[str, str] = {}  # chair id -> the robot whose ride it is
        self._parked_at: dict[str, float] = {}  # object id -> when it was really parked

    def populate(self, *, people: int, obstacles: int, seed: int, start_s: float = 0.0) -> None:
        """Scenario-seeded people and parked objects (``sim.people``, ``sim.parked``)."""
        self.crowd = Crowd(self.hospital, people, seed=seed) if people else None
        self.parked = parked_schedule(self.hospital, obstacles, seed=seed, start_s=start_s)

    def park(self, obj: ParkedObject) -> None:
        """Park ``obj`` at its time, wherever it is (a test's or the staff's own bed)."""
        self.parked.append(obj)
        self._parked_at[obj.object_id] = obj.t_on_s

    def present_parked(self, t_s: float) -> list[Footprint]:
        return [
            p.footprint()
            for p in self.parked
            if p.present(t_s) and self._parked_at.get(p.object_id, math.inf) <= t_s
        ]

    def _park_due(self, t_s: float, bodies: Sequence[Footprint]) -> None:
        """Park the scheduled objects due now whose spot is clear (module docstring)."""
        for p in self.parked:
            if p.object_id in self._parked_at or not p.present(t_s):
                continue
            spot = p.footprint()
            if all(clearance_m(spot, b) > PARK_CLEAR_M for b in bodies):
                self._parked_at[p.object_id] = t_s

    def others(self, t_s: float) -> list[Footprint]:
        """People, parked objects and remote bodies at ``t_s``."""
        out = self.crowd.footprints() if self.crowd is not None else []
        out += self.present_parked(t_s)
        if self.remote is not None:
            out += self.remote.footprints(t_s)
        return out

    def remote_chairs(self, t_s: float) -> list[RemoteChair]:
        return self.remote.chairs(t_s) if self.remote is not None else []

    def step(self, t_s: float, own: Sequence[Footprint]) -> list[Collision]:
        """Park what is due, move the people to ``t_s`` and check every contact; returns
        new collisions."""
        seen = self.remote.snapshot() if self.remote is not None else list(own)
        if any(p.object_id not in self._parked_at for p in self.parked):
            people = self.crowd.footprints() if self.crowd is not None else []
            self._park_due(t_s, [*seen, *people])
        if self.crowd is not None:
            self.crowd.step(t_s, seen + self.present_parked(t_s))
        others = self.others(t_s)
        local = [True] * len(own) + [self._local(f) for f in others]
        return self.contacts.check(t_s, [*own, *others], local)

    @staticmethod
    def _local(f: Footprint) -> bool:
        return f.kind not in ("robot", "chair")  # people and objects: every shard's own


def near(bodies: Iterable[Footprint], x_m: float, y_m: float, reach_m: float) -> list[Footprint]:
    """The bodies whose bounding circle comes within ``reach_m`` of (x, y)."""
    return [b for b in bodies if math.hypot(b.x_m - x_m, b.y_m - y_m) < reach_m + b.bound_m]
