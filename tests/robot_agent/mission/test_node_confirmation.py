"""A ride's arrivals name the floor tag that confirmed them; without the tag it still arrives."""

from __future__ import annotations

import pytest
from mission_kit import CorridorRide, ride_corridor_map, without_tags

from robot_agent.mission.states import MissionState

pytestmark = pytest.mark.e2e  # whole simulated rides

RIDE_KINDS = ["arrived", "docked", "arrived", "undocked", "completed"]


def finished(ride: CorridorRide) -> CorridorRide:
    ride.run_until(lambda: ride.executor.state is MissionState.FINISHED, max_s=200.0)
    return ride


@pytest.mark.parametrize("gone_from", ["floor", "floor_and_map"])
def test_without_the_destinations_tag_the_ride_arrives_unconfirmed(gone_from: str) -> None:
    corridor = ride_corridor_map()
    peeled = without_tags(corridor, {2})  # x-ray's tag, 0.94 m from the station
    if gone_from == "floor":  # peeled off (or too dirty to read): the map still has it
        ride = finished(CorridorRide(seed=1, hospital=corridor, floor=peeled))
    else:
        ride = finished(CorridorRide(seed=1, hospital=peeled))
    events = ride.executor.events
    assert [e.kind for e in events] == RIDE_KINDS
    arrivals = [(e.station, e.tag_id) for e in events if e.kind == "arrived"]
    assert arrivals == [("ward", 1), ("xray", None)]
    # delivered all the same, on dead reckoning from the ward's fix (5 m back)
    chair = ride.world.truth.chair_pose(ride.placement.chair_id)
    assert abs(chair.x_m - (5.0 + 0.64)) < 0.05 and abs(chair.y_m - 6.0) < 0.03
    checks = [(c.node_id, c.tag_id) for c in ride.executor.context.confirmer.checks]
    assert checks == [("n1", 1), ("n2", None)]
    warnings = {e.code for e in ride.executor.status().errors}
    assert ("tag_2_missing" in warnings) == (gone_from == "floor")
