"""Beds and carts left on a tape for minutes, then taken away (scenario-seeded).

A porter parks a bed or a cart on a lane, lengthwise over the tape, somewhere
at least ``STATION_CLEAR_M`` from every station; it stands there from ``t_on_s`` to
``t_off_s``. The schedule is a pure function of the map, the count, the seed and
the horizon, so every shard of a fleet parks the same objects at the same times.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

import numpy as np

from protocol.hospital_map import HospitalMap
from sim.footprints import BodyKind, Footprint

# (half length, half width, bottom, top) [m]: a hospital bed, a supply cart
SHAPES: dict[str, tuple[float, float, float, float]] = {
    "bed": (1.05, 0.48, 0.0, 0.65),
    "cart": (0.45, 0.27, 0.0, 0.95),
}
STATION_CLEAR_M = 2.0  # [m] objects are not parked this close to a station
APPEAR_S = (20.0, 240.0)  # [s] when in the run an object is parked
STAY_S = (60.0, 240.0)  # [s] and for how long


@dataclass(frozen=True, slots=True)
class ParkedObject:
    """One bed or cart on the floor from ``t_on_s`` until ``t_off_s``."""

    object_id: str
    kind: BodyKind
    x_m: float
    y_m: float
    yaw_rad: float
    t_on_s: float
    t_off_s: float

    def present(self, t_s: float) -> bool:
        return self.t_on_s <= t_s < self.t_off_s

    def footprint(self) -> Footprint:
        hx, hy, z0, z1 = SHAPES[self.kind]
        return Footprint(
            self.object_id,
            self.kind,
            self.x_m,
            self.y_m,
            self.yaw_rad,
            hx,
            hy,
            z0_m=z0,
            z1_m=z1,
            owner=self.object_id,
        )


def parked_schedule(
    hospital: HospitalMap, count: int, *, seed: int, start_s: float = 0.0
) -> list[ParkedObject]:
    """``count`` objects on the map's tapes, alternately beds and carts."""
    if count < 0:
        raise ValueError(f"obstacles: {count} must be >= 0")
    stations = np.array([[s.pose.x, s.pose.y] for s in hospital.stations]).reshape(-1, 2)
    lanes = [np.asarray(lane.centreline, dtype=np.float64) for lane in hospital.lanes]
    out: list[ParkedObject] = []
    for k in range(count):
        rng = random.Random(f"parked:{seed}:{k}")
        kind: BodyKind = "bed" if k % 2 == 0 else "cart"
        for _ in range(200):
            pts = lanes[rng.randrange(len(lanes))]
            if len(pts) < 240:
                continue
            i = rng.randrange(110, len(pts) - 110)  # its whole length on straight tape
            p, d = pts[i], pts[i + 100] - pts[i - 100]
            straight = abs(float(np.linalg.norm(d)) - 2.0) < 0.02
            if not straight:
                continue
            if (
                len(stations)
                and float(np.min(np.linalg.norm(stations - p, axis=1))) < STATION_CLEAR_M
            ):
                continue
            on = start_s + rng.uniform(*APPEAR_S)
            yaw = math.atan2(float(d[1]), float(d[0]))
            out.append(
                ParkedObject(
                    f"{kind}-{k + 1}",
                    kind,
                    float(p[0]),
                    float(p[1]),
                    yaw,
                    on,
                    on + rng.uniform(*STAY_S),
                )
            )
            break
    return out
