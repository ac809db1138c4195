"""The simulated floor's people and parked objects as the dashboard draws them.

``floor_snapshot`` turns a ``sim.world.World``'s bodies (``sim.people``,
``sim.parked``) into the ``protocol.floor_objects.FloorSnapshot`` a simulator
publishes: the ground truth of the demo's world, which only a simulator has (a real
deployment's dashboard knows only what its robots report blocks them).
"""

from __future__ import annotations

from protocol.floor_objects import FloorObject, FloorSnapshot
from sim.world import World


def floor_snapshot(world: World) -> FloorSnapshot:
    """Every person, and every bed and cart parked now, at the world's clock."""
    bodies = world.bodies
    objects: list[FloorObject] = []
    for f in bodies.crowd.footprints() if bodies.crowd is not None else []:
        objects.append(
            FloorObject(
                id=f.body_id,
                kind="person",
                x_m=f.x_m,
                y_m=f.y_m,
                radius_m=f.radius_m,
                height_m=f.z1_m,
                speed_mps=f.speed_mps,
            )
        )
    for f in bodies.present_parked(world.t_s):
        if f.kind not in ("bed", "cart"):
            continue
        objects.append(
            FloorObject(
                id=f.body_id,
                kind="bed" if f.kind == "bed" else "cart",
                x_m=f.x_m,
                y_m=f.y_m,
                yaw_rad=f.yaw_rad,
                length_m=2.0 * f.half_x_m,
                width_m=2.0 * f.half_y_m,
                height_m=f.z1_m,
            )
        )
    return FloorSnapshot(t_s=world.t_s, objects=objects)
