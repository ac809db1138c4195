"""The agent drives only the released base of an order (VDA 5050): it stops at the last
released node and goes on when an order update with a higher update id releases more."""

from __future__ import annotations

import pytest
from mission_kit import CorridorRide, ride_corridor_map

from robot_agent.mission.run_plan import run_end
from robot_agent.mission.states import MissionState
from routing import plan_route
from routing.orders import OrderSegment, build_order, with_base


def test_a_run_ends_at_the_last_released_node_even_a_transfer() -> None:
    h = ride_corridor_map()
    order = build_order(
        "ride-1",
        [
            OrderSegment(
                plan_route(h, "depot", "ward", mode="any"), "standalone", "ward", ("dock",)
            ),
            OrderSegment(
                plan_route(h, "ward", "xray", mode="towing"), "towing", "xray", ("undock",)
            ),
        ],
        hospital=h,
    )
    assert run_end(order, 0) == 1  # the dock node, whatever is released
    held = with_base(order, 1, order_update_id=0)
    assert held.base_end == 1 and not held.edges[1].released
    assert run_end(held, 1) == 2  # from the dock node: the towing edge, once released
    assert with_base(order, 0, order_update_id=0).base_end == 0
    with pytest.raises(ValueError, match=r"released_edges: 3 is not in 0\.\.2"):
        with_base(order, 3, order_update_id=0)


@pytest.mark.e2e  # a simulated ride
def test_the_robot_docks_then_waits_at_the_base_end_and_tows_on_the_update() -> None:
    ride = CorridorRide(seed=3)
    ex = ride.executor
    order = with_base(ride.order, 1, order_update_id=1)  # to the pickup and dock, no further
    assert ex.accept_order(order) is None  # an update of the accepted order
    ride.run_until(lambda: ex.awaiting_release, max_s=120.0)
    assert ex.state is MissionState.WAITING and ex.patient_on_board
    x_wait = ride.world.truth.robot_pose("r1").x_m
    with pytest.raises(AssertionError, match="not done"):
        ride.run_until(lambda: not ex.awaiting_release, max_s=3.0)  # nothing released: it stays
    assert abs(ride.world.truth.robot_pose("r1").x_m - x_wait) < 0.02
    assert [e.kind for e in ex.events][-1] == "docked"
    assert ex.progress() is not None and ex.progress().order_update_id == 1
    assert ex.accept_order(with_base(ride.order, 2, order_update_id=2)) is None
    ride.run_until(lambda: ex.state in (MissionState.FINISHED, MissionState.FAILED), max_s=120.0)
    assert ride.kinds()[-3:] == ["arrived", "undocked", "completed"]
