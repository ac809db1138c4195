"""Two shards of a fleet on one floor: each sees the other's robot, one reports the
collision, and both move the same people."""

from __future__ import annotations

import math

import numpy as np
import pytest

from harness.fleet.exchange import SLOT, FleetExchange
from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap
from sim.contacts import Collision
from sim.world import World

SYNC_S = 0.1


def corridor() -> HospitalMap:
    return HospitalMap.model_validate(
        {
            "format_version": 1,
            "name": "exchange corridor",
            "floor": {"size_m": [30.0, 12.0]},
            "lanes": [
                {"id": "red", "color": "red", "rgb": [200, 30, 30], "path": [[1, 6], [29, 6]]}
            ],
            "stations": [],
        }
    )


def shards(people: int = 0) -> tuple[list[World], list[FleetExchange]]:
    ids = ("a", "b")
    shared = [0.0] * (2 * SLOT * len(ids))  # a list slices like the shared Array
    worlds, exchanges = [], []
    for rid, pose in (("a", Pose2D(10.0, 6.0, 0.0)), ("b", Pose2D(12.5, 6.0, math.pi))):
        world = World(corridor())
        world.add_robot(rid, pose)
        world.bodies.populate(people=people, obstacles=0, seed=5)
        exchange = FleetExchange(shared, ids, world, lambda _rid: None)
        world.bodies.remote = exchange
        worlds.append(world)
        exchanges.append(exchange)
    return worlds, exchanges


def run(worlds: list[World], exchanges: list[FleetExchange], seconds: float) -> None:
    barrier = 0
    for ex, w in zip(exchanges, worlds, strict=True):
        ex.publish(barrier, w.t_s)
    for ex in exchanges:
        ex.collect(barrier)
    for _ in range(round(seconds / SYNC_S)):
        for w in worlds:
            for rid in w.robot_ids:
                w.robot(rid).body.command((10.0, 10.0, 10.0, 10.0))  # 0.5 m/s ahead
            w.run(SYNC_S)
        barrier += 1
        for ex, w in zip(exchanges, worlds, strict=True):
            ex.publish(barrier, w.t_s)
        for ex in exchanges:
            ex.collect(barrier)


def test_robots_of_two_shards_collide_once_reported_by_one_shard() -> None:
    worlds, exchanges = shards()
    run(worlds, exchanges, 3.0)
    hits = [[e for e in w.drain_events() if isinstance(e, Collision)] for w in worlds]
    assert [len(h) for h in hits] == [1, 0]  # shard of "a" reports the pair a-b
    hit = hits[0][0]
    assert (hit.body_a, hit.body_b, hit.kind) == ("a", "b", "robot-robot")
    assert hit.speed_a_mps == pytest.approx(0.5, abs=0.03)
    assert hit.speed_b_mps == pytest.approx(0.5, abs=0.03)
    # they meet at 11.25 m (2.5 m apart, bodies 0.56 m long); the other robot is
    # extrapolated from the last exchange, so the contact is seen within a step or two
    assert hit.x_m == pytest.approx(11.25, abs=0.03)


def test_a_shard_s_depth_camera_sees_the_other_shard_s_robot() -> None:
    worlds, exchanges = shards()
    run(worlds, exchanges, 0.5)
    profile = worlds[0].range_profile("a")
    ahead = profile.ranges_m[np.abs(profile.bearings_rad) < math.radians(5.0)]
    a_x = worlds[0].truth.robot_pose("a").x_m
    b_x = worlds[1].truth.robot_pose("b").x_m
    expected = (b_x - 0.28) - (a_x + 0.26)  # b's front face from a's depth camera
    got = ahead[np.isfinite(ahead)]
    assert len(got) > 0.8 * len(ahead)
    assert float(np.median(got)) == pytest.approx(expected, abs=0.06)


def test_every_shard_moves_the_same_people() -> None:
    worlds, exchanges = shards(people=6)
    run(worlds, exchanges, 20.0)
    crowds = [w.bodies.crowd for w in worlds]
    assert crowds[0] is not None and crowds[1] is not None
    assert [(f.x_m, f.y_m) for f in crowds[0].footprints()] == [
        (f.x_m, f.y_m) for f in crowds[1].footprints()
    ]
