"""The shards of ``bench fleet`` share one floor: poses and footprints at every barrier.

Every shard writes, for each of its robots, a slot of ``SLOT`` doubles into a shared
array (``multiprocessing.Array``, like the clocks): the robot's pose and velocity in
G and the chair of its ride (waiting or towed: catalog model and pose) at the
barrier's simulated time; after the barrier it reads every other shard's slots, so
its world holds their robots and chairs as moving obstacles (``sim.floor_bodies.
RemoteBodies``), extrapolated at their speeds until the next barrier. The array has
two banks, written alternately, so a fast shard writing barrier k+1's slots never
overwrites barrier k's before a slow one has read them.

People yield to the snapshot of the whole fleet at the last barrier (this shard's
robots as published, not as they are now), which is the same in every shard, so
every shard's people walk the same way.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

from protocol.robot import WHEELCHAIR_CATALOG, MecanumSpec
from sim.floor_bodies import RemoteChair
from sim.footprints import Footprint, chair_footprint, robot_footprint
from sim.world import World

SLOT = 11  # valid, x, y, yaw, vx, vy, chair model (-1: none), chair x, y, yaw, t
MODELS = list(WHEELCHAIR_CATALOG)


class FleetExchange:
    """One shard's side of the shared floor (see the module docstring)."""

    def __init__(
        self,
        shared: Any,
        fleet_ids: tuple[str, ...],
        world: World,
        chair_of: Callable[[str], str | None],
    ) -> None:
        if len(shared) < 2 * SLOT * len(fleet_ids):
            raise ValueError(f"exchange: {len(shared)} doubles for {len(fleet_ids)} robots")
        self.shared = shared
        self.fleet_ids = fleet_ids
        self.world = world
        self.chair_of = chair_of
        self.own = [i for i, rid in enumerate(fleet_ids) if rid in world.robot_ids]
        self._drive: MecanumSpec = world.spec.drive
        self._remote: list[tuple[Footprint, Footprint | None, RemoteChair | None]] = []
        self._snapshot: list[Footprint] = []
        self._t_s = 0.0
        self.exchanges = 0

    def publish(self, barrier: int, t_s: float) -> None:
        """This shard's robots into bank ``barrier % 2`` (before the barrier)."""
        base = (barrier % 2) * SLOT * len(self.fleet_ids)
        for i in self.own:
            robot = self.world.robot(self.fleet_ids[i])
            x, y, yaw = robot.body.pose
            vx, vy = robot.velocity_g
            model, cx, cy, cyaw = -1.0, 0.0, 0.0, 0.0
            chair_id = self.chair_of(robot.robot_id)
            if chair_id is not None and chair_id in self.world.chair_ids:
                chair = self.world.wheelchair(chair_id)
                model = float(MODELS.index(chair.model.name))
                cx, cy, cyaw = chair.pose
            k = base + i * SLOT
            self.shared[k : k + SLOT] = [1.0, x, y, yaw, vx, vy, model, cx, cy, cyaw, t_s]

    def collect(self, barrier: int) -> None:
        """Every robot's slot from bank ``barrier % 2`` (after the barrier)."""
        n = len(self.fleet_ids)
        base = (barrier % 2) * SLOT * n
        values = self.shared[base : base + SLOT * n]
        own = set(self.own)
        self._remote, self._snapshot = [], []
        for i, rid in enumerate(self.fleet_ids):
            v = values[i * SLOT : (i + 1) * SLOT]
            if v[0] != 1.0:
                continue
            self._t_s = v[10]
            robot = robot_footprint(rid, self._drive, (v[1], v[2], v[3]), (v[4], v[5]))
            chair = remote = None
            if v[6] >= 0.0:
                model = WHEELCHAIR_CATALOG[MODELS[int(v[6])]]
                docked = math.hypot(v[7] - v[1], v[8] - v[2]) < model.l_v_m + 0.2
                speed = (v[4], v[5]) if docked else (0.0, 0.0)
                pose = (v[7], v[8], v[9])
                chair = chair_footprint(f"{rid}:chair", model, pose, speed, owner=rid)
                remote = RemoteChair(pose, model)
            self._snapshot += [robot] if chair is None else [robot, chair]
            if i not in own:
                self._remote.append((robot, chair, remote))
        self.exchanges += 1

    # --- sim.floor_bodies.RemoteBodies -------------------------------------------------
    def footprints(self, t_s: float) -> list[Footprint]:
        dt = max(t_s - self._t_s, 0.0)
        out: list[Footprint] = []
        for robot, chair, _ in self._remote:
            for f in (robot, chair):
                if f is not None:
                    out.append(_moved(f, dt))
        return out

    def chairs(self, t_s: float) -> list[RemoteChair]:
        dt = max(t_s - self._t_s, 0.0)
        out = []
        for _, chair, remote in self._remote:
            if remote is None or chair is None:
                continue
            x, y, yaw = remote.pose
            out.append(
                RemoteChair((x + chair.vx_mps * dt, y + chair.vy_mps * dt, yaw), remote.true_model)
            )
        return out

    def snapshot(self) -> list[Footprint]:
        return self._snapshot


def _moved(f: Footprint, dt_s: float) -> Footprint:
    if dt_s <= 0.0 or (f.vx_mps == 0.0 and f.vy_mps == 0.0):
        return f
    return Footprint(
        f.body_id,
        f.kind,
        f.x_m + f.vx_mps * dt_s,
        f.y_m + f.vy_mps * dt_s,
        f.yaw_rad,
        f.half_x_m,
        f.half_y_m,
        f.radius_m,
        f.z0_m,
        f.z1_m,
        f.vx_mps,
        f.vy_mps,
        f.owner,
        f.bound_m,
    )
