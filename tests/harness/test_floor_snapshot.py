"""The simulated floor's people and parked objects, as the simulator publishes them."""

from __future__ import annotations

import httpx
import pytest
from harness_maps import CORRIDOR

from harness.fleet.floor_snapshot import floor_snapshot
from harness.fleet.sim_floor import PUBLISH_EVERY_S, SimFloor
from protocol.floor_objects import FloorSnapshot
from protocol.hospital_map import parse_map
from sim.parked import ParkedObject
from sim.people import Crowd
from sim.world import World


def test_the_snapshot_holds_every_person_and_what_is_parked_now() -> None:
    hospital = parse_map(CORRIDOR, "corridor")
    world = World(hospital, seed=0)
    world.bodies.crowd = Crowd(hospital, 3, seed=4)
    world.bodies.park(ParkedObject("bed-1", "bed", 7.0, 6.0, 0.3, 0.0, 25.0))
    world.bodies.park(ParkedObject("cart-1", "cart", 12.0, 6.0, 0.0, 30.0, 90.0))  # later
    snap = floor_snapshot(world)
    people = [o for o in snap.objects if o.kind == "person"]
    assert [(p.x_m, p.y_m) for p in people] == [(q.x_m, q.y_m) for q in world.bodies.crowd.people]
    assert {p.radius_m for p in people} == {0.3}
    (bed,) = [o for o in snap.objects if o.kind != "person"]  # the cart is not there yet
    assert (bed.id, bed.x_m, bed.y_m, bed.yaw_rad) == ("bed-1", 7.0, 6.0, 0.3)
    assert (bed.length_m, bed.width_m) == pytest.approx((2.1, 0.96))
    # what crosses the process boundary comes back the same
    assert FloorSnapshot.model_validate_json(snap.model_dump_json()) == snap


async def test_a_published_floor_follows_the_simulated_clock() -> None:
    floor = SimFloor(parse_map(CORRIDOR, "corridor"), seed=3, speed=0.0, people=2)
    url = floor.publish_floor()
    try:
        for _ in range(5):
            await floor.advance(0.1)
        async with httpx.AsyncClient() as http:
            snap = FloorSnapshot.model_validate_json((await http.get(url)).content)
        # published every 0.2 s of the simulated clock: at most that old, and not the first
        assert 0.0 < snap.t_s <= floor.world.t_s <= snap.t_s + PUBLISH_EVERY_S + 1e-9
        crowd = floor.world.bodies.crowd
        assert crowd is not None and len(snap.objects) == 2
        assert all(o.kind == "person" for o in snap.objects)
        assert floor.world.t_s == pytest.approx(0.5)
        assert {o.id for o in snap.objects} == {p.person_id for p in crowd.people}
    finally:
        assert floor.publisher is not None
        floor.publisher.close()
