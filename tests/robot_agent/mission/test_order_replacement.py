"""A ride order replaces a return order mid-drive: the robot turns to the ride, from where it is.

The dispatcher keeps a returning robot assignable (server/services/homing.py), so
the agent must take a ride order while it drives an order without actions.
"""

from __future__ import annotations

import pytest
from mission_kit import CorridorRide

from robot_agent.mission.states import MissionState
from routing import plan_route, plan_route_from_pose
from routing.orders import OrderSegment, build_order, ride_order

pytestmark = pytest.mark.e2e  # a whole simulated ride


def test_a_ride_order_replaces_a_return_order_while_driving() -> None:
    ride = CorridorRide(seed=5)  # at the depot (x = 3), the ride order already accepted
    h, ex = ride.hospital, ride.executor
    # the robot is "returning" along the lane toward the ward when the ride comes
    back = build_order("return-r1-abc", [OrderSegment(plan_route(h, "depot", "ward", mode="any"),
                                                      "standalone", "ward", ())], hospital=h)  # fmt: skip
    assert ex.accept_order(back) is None
    ride.run_until(lambda: ride.world.truth.robot_pose("r1").x_m > 6.0, max_s=30.0)
    assert ex.phase() == "returning"
    pose = ex.robot_pose()
    order = ride_order("ride-7-abc", hospital=h,
                       to_pickup=plan_route_from_pose(h, pose.x_m, pose.y_m, "ward", mode="any"),
                       pickup="ward", towing=plan_route(h, "ward", "xray", mode="towing"),
                       destination="xray", wheelchair_model="standard-18")  # fmt: skip
    assert ex.accept_order(order) is None
    ride.run_until(lambda: ex.state in (MissionState.FINISHED, MissionState.FAILED), max_s=200.0)
    kinds = [(e.kind, e.order_id) for e in ex.events if e.order_id == order.order_id]
    assert [k for k, _ in kinds] == ["arrived", "docked", "arrived", "undocked", "completed"]
    assert not [e for e in ex.events if e.order_id == back.order_id]  # replaced, not reported
    chair = ride.world.truth.chair_pose(ride.placement.chair_id)
    assert abs(chair.x_m - (5.0 + 0.64)) < 0.05 and abs(chair.y_m - 6.0) < 0.03
