"""The world around a ride: chairs at pickups, seeded placement errors, delivered chairs leave."""

from __future__ import annotations

import math
import random

import pytest
from harness_maps import CORRIDOR

from cli.bench.rides import summarize
from harness.rides.chairs import RideWorld, grippable_models, placement_error
from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap
from protocol.robot import WHEELCHAIR_CATALOG, RobotSpec
from routing import plan_route
from routing.orders import ride_order
from sim.world import World


@pytest.fixture
def world() -> World:
    world = World(HospitalMap.model_validate(CORRIDOR), seed=5)
    world.add_robot("r1", Pose2D(3.0, 6.0, 0.0))
    return world


@pytest.mark.slow
def test_placement_errors_are_small_with_a_seeded_share_outside_capture() -> None:
    rng = random.Random(1)
    errors = [placement_error(rng) for _ in range(4000)]
    lateral = [abs(e[0]) for e in errors]
    outside = sum(abs(e[0]) > 0.05 or abs(e[1]) > math.radians(8.0) for e in errors) / len(errors)
    assert 0.025 < outside < 0.07  # "a small share" (4.5 % by design)
    inside = sorted(x for x in lateral if x <= 0.05)
    assert inside[len(inside) // 2] < 0.012  # typical parking is within about a centimetre
    assert all(abs(e[2]) <= 0.05 for e in errors)
    assert placement_error(random.Random(9)) == placement_error(random.Random(9))


def test_only_models_the_pads_can_grip_are_drawn_at_random() -> None:
    models = grippable_models(RobotSpec())
    assert "extra-wide-26" not in models
    assert set(models) == {"standard-18", "transport-compact", "bariatric-22"}


def test_a_ride_order_puts_its_chair_at_the_pickup(world: World) -> None:
    h = world.hospital
    order = ride_order(
        "o1",
        hospital=h,
        to_pickup=plan_route(h, "depot", "ward", mode="any"),
        pickup="ward",
        towing=plan_route(h, "ward", "xray", mode="towing"),
        destination="xray",
        wheelchair_model="bariatric-22",
    )
    placement = RideWorld(world, seed=2).on_order(order)
    assert placement is not None and placement.model == "bariatric-22"
    chair = world.truth.chair_pose(placement.chair_id)
    docked = (
        h.station("ward")
        .pose.pose()
        .compose(Pose2D(-WHEELCHAIR_CATALOG["bariatric-22"].l_v_m, 0.0, 0.0))
    )
    assert chair.distance_to(docked) < 0.12
    assert abs(math.remainder(chair.yaw_rad - docked.yaw_rad, 2 * math.pi)) < math.radians(12)


def test_unknown_model_is_refused_with_the_catalog(world: World) -> None:
    with pytest.raises(ValueError, match=r"wheelchair: unknown model 'rocket'.*standard-18"):
        RideWorld(world, seed=1, model="rocket")


def test_a_new_ride_at_the_same_pickup_first_clears_the_old_chair(world: World) -> None:
    rides = RideWorld(world, seed=3)
    first = rides.place("ward")
    second = rides.place("ward")
    assert world.chair_ids == [second.chair_id] and first.chair_id != second.chair_id


def test_bench_summary_counts_and_percentiles() -> None:
    def ride(seed: int, ok: bool, stop: float | None) -> dict[str, object]:
        return {"seed": seed, "completed": ok, "outcome": "completed" if ok else "lane_lost",
                "reason": "" if ok else "lane red lost", "robot_start": "depot", "pickup": "ward",
                "destination": "xray", "wheelchair": "standard-18", "lighting": "nominal",
                "stop_error_m": stop, "cross_track_rms_m": 0.01, "sim_time_s": 100.0,
                "docking_attempts": 1, "lane_losses": 0 if ok else 3, "coupling_faults": 0,
                "collisions": 0, "chair_outside_capture": False, "stops": 3, "stops_confirmed": 2 if ok else 0}  # fmt: skip

    rides = [ride(i, True, 0.01 * (i + 1)) for i in range(19)] + [ride(19, False, None)]
    s = summarize(rides, wall_s=50.0, workers=2)
    assert s["collisions"] == 0
    assert (s["rides"], s["completed"], s["success_rate"]) == (20, 19, 0.95)
    assert s["median_stop_error_m"] == 0.1 and s["p95_stop_error_m"] == pytest.approx(0.181)
    assert s["failures"] == [{"seed": 19, "outcome": "lane_lost", "reason": "lane red lost",
                              "robot_start": "depot", "pickup": "ward", "destination": "xray",
                              "wheelchair": "standard-18", "lighting": "nominal"}]  # fmt: skip
    assert s["aggregate_real_time_factor"] == 40.0 and s["lane_losses"] == 3
    assert (s["stops"], s["stops_confirmed"]) == (60, 38)


def test_a_resent_order_does_not_place_a_second_chair_under_the_robot() -> None:
    from harness.fleet.sim_floor import SimFloor

    floor = SimFloor(HospitalMap.model_validate(CORRIDOR), seed=4, speed=0.0)
    floor.world.add_robot("r1", Pose2D(3.0, 6.0, 0.0))
    h = floor.world.hospital
    order = ride_order(
        "o1",
        hospital=h,
        to_pickup=plan_route(h, "depot", "ward", mode="any"),
        pickup="ward",
        towing=plan_route(h, "ward", "xray", mode="towing"),
        destination="xray",
    )
    hook = floor.order_hook("r1")
    hook(order)
    first = list(floor.world.chair_ids)
    hook(order)  # the dispatcher re-sends it after a reconnect
    assert floor.world.chair_ids == first and len(first) == 1


def test_a_ride_cancelled_before_pickup_takes_its_waiting_chair_away() -> None:
    from harness.fleet.sim_floor import SimFloor
    from robot_agent.mission.events import MissionEvent

    floor = SimFloor(HospitalMap.model_validate(CORRIDOR), seed=4, speed=0.0)
    floor.world.add_robot("r1", Pose2D(3.0, 6.0, 0.0))
    h = floor.world.hospital
    order = ride_order(
        "o1",
        hospital=h,
        to_pickup=plan_route(h, "depot", "ward", mode="any"),
        pickup="ward",
        towing=plan_route(h, "ward", "xray", mode="towing"),
        destination="xray",
    )
    floor.order_hook("r1")(order)
    assert len(floor.world.chair_ids) == 1 and floor.chair_of("r1") is not None
    reason = "cancelled by the dispatcher before pickup"
    floor.event_hook("r1")(MissionEvent("cancelled", "o1", 12.0, reason=reason))
    assert not list(floor.world.chair_ids)
    assert floor.chair_of("r1") is None
