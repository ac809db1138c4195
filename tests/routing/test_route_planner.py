"""Colour-route planning on inline maps: transfers, preferences, errors, geometry."""

from __future__ import annotations

import math

import pytest
import routing_maps as maps

from routing import RouteError, RoutePlanner, plan_route, plan_route_from_pose, planner_for


def test_parallel_lanes_need_one_transfer() -> None:
    route = plan_route(maps.parallel_bundle(), "A", "B", mode="towing")
    assert route.colors == ("red", "blue")
    assert route.transfers == 1
    # Step across where the bundle starts: red ends 0.11 m short of blue's first point
    # (within reach, 0.15 m), so red 2 -> 4.89, a 0.15 m step, blue 0 -> 14.9 m.
    first, last = route.legs
    assert first.end_xy == pytest.approx((4.89, 2.0), abs=0.02)
    assert last.start_xy == pytest.approx((5.0, 2.1), abs=0.01)
    step_m = math.dist(first.end_xy, last.start_xy)
    assert step_m <= 0.15
    assert route.distance_m == pytest.approx(first.distance_m + step_m + last.distance_m, abs=1e-9)
    assert route.distance_m == pytest.approx(2.89 + 0.15 + 14.9, abs=0.03)
    assert first.start_xy == pytest.approx((2.0, 2.0), abs=0.01)
    assert last.end_xy == pytest.approx((15.0, 7.0), abs=0.01)
    # Blue turns from east to north at its corner: a left turn, hinted on the blue leg.
    assert [t.turn for t in last.turns] == ["left"]
    assert last.turns[0].s_m == pytest.approx(10.0, abs=0.02)


def test_station_inside_a_bundle_transfers_at_the_station() -> None:
    route = plan_route(maps.parallel_bundle(), "C", "B", mode="towing")
    assert route.transfers == 1
    assert route.colors == ("blue",)
    assert route.legs[0].start_xy == pytest.approx((10.0, 2.1), abs=0.01)
    assert route.distance_m == pytest.approx(0.1 + 5.0 + 4.9, abs=0.02)


def test_towing_prefers_one_colour_over_a_shorter_two_transfer_route() -> None:
    hospital = maps.detour_or_shortcut()
    towing = plan_route(hospital, "S", "G", mode="towing")
    assert towing.colors == ("green",)
    assert towing.transfers == 0
    assert towing.distance_m == pytest.approx(32.0, abs=0.02)
    # Going round the U: past red's junction, two right corners, red's other junction.
    assert [t.turn for t in towing.legs[0].turns] == ["straight", "right", "right", "straight"]

    alone = plan_route(hospital, "S", "G", mode="any", transfer_cost_m=5.0)
    assert alone.colors == ("green", "red", "green")
    assert alone.transfers == 2
    assert alone.distance_m == pytest.approx(20.0, abs=0.02)
    # Leaving green's west arm (heading north) onto red (heading east) is a right turn.
    assert alone.legs[0].turns[-1].turn == "right"


def test_a_high_transfer_cost_makes_any_mode_take_the_detour() -> None:
    route = plan_route(maps.detour_or_shortcut(), "S", "G", mode="any", transfer_cost_m=7.0)
    # 20 + 2 * 7 = 34 m equivalent > 32 m of green alone.
    assert route.colors == ("green",)
    assert route.transfers == 0


def test_unreachable_station_gives_a_reason() -> None:
    with pytest.raises(RouteError) as err:
        plan_route(maps.islands(), "N", "S", mode="towing")
    assert err.value.reason == "no lane connects station 'N' to 'S'"


def test_unknown_station_is_named() -> None:
    with pytest.raises(RouteError) as err:
        plan_route(maps.islands(), "N", "Cafeteria", mode="any")
    assert "unknown station 'Cafeteria'" in err.value.reason
    assert "Charger North" in err.value.reason  # lists what the map does have


@pytest.mark.parametrize("radius_m", [0.5, 2.0])
def test_leg_distance_matches_lane_geometry(radius_m: float) -> None:
    hospital = maps.rounded_corner(radius_m)
    route = plan_route(hospital, "Start", "End", mode="towing")
    (leg,) = route.legs
    # Straight runs shortened by the tangent length r on each side, plus the quarter arc.
    expected = 10.0 + 6.0 - 2 * radius_m + math.pi * radius_m / 2
    assert leg.distance_m == pytest.approx(expected, abs=0.01)
    assert leg.distance_m == pytest.approx(hospital.lane("teal").length_m, abs=0.01)
    assert leg.direction == 1
    assert [t.turn for t in leg.turns] == ["left"]

    back = plan_route(hospital, "End", "Start", mode="any")  # End faces on, off the lane's end
    assert back.legs[0].direction == -1
    assert back.legs[0].distance_m == pytest.approx(expected, abs=0.01)
    assert [t.turn for t in back.legs[0].turns] == ["right"]  # the same corner, driven back


def test_route_from_a_pose_snaps_and_may_start_on_a_neighbouring_lane() -> None:
    hospital = maps.parallel_bundle()
    # 0.2 m south of red; blue runs 0.10 m north of red here.
    route = plan_route_from_pose(hospital, 8.0, 1.8, "B", mode="any")
    assert route.colors == ("blue",)
    assert route.transfers == 1
    assert route.legs[0].start_xy == pytest.approx((8.0, 2.1), abs=0.01)
    assert route.distance_m == pytest.approx(0.1 + 7.0 + 4.9, abs=0.02)


def test_route_from_a_pose_on_the_goal_lane_needs_no_transfer() -> None:
    route = plan_route_from_pose(maps.parallel_bundle(), 6.0, 2.0, "A", mode="any")
    assert route.colors == ("red",)
    assert route.transfers == 0
    assert route.legs[0].direction == -1
    assert route.distance_m == pytest.approx(4.0, abs=0.01)


def test_pose_far_from_every_lane_is_refused() -> None:
    with pytest.raises(RouteError) as err:
        plan_route_from_pose(maps.parallel_bundle(), 8.0, 6.0, "B", mode="any")
    assert "from the nearest lane" in err.value.reason
    assert "(8.00, 6.00)" in err.value.reason


def test_same_start_and_goal_is_an_empty_route() -> None:
    route = plan_route(maps.parallel_bundle(), "A", "A", mode="towing")
    assert route.legs == ()
    assert route.distance_m == 0.0
    assert route.eta_s(0.5) == 0.0


def test_nearest_charger_is_the_cheapest_reachable_one() -> None:
    planner = RoutePlanner(maps.islands())
    name, route = planner.plan_to_nearest("S", kind="charger", mode="any")
    assert name == "Charger South"  # Charger North is closer as the crow flies, but unreachable
    assert route.distance_m == pytest.approx(15.0, abs=0.01)
    with pytest.raises(RouteError) as err:
        planner.plan_to_nearest("S", kind="depot", mode="any")
    assert err.value.reason == "the map has no depot station"


def test_eta_adds_a_pause_per_transfer() -> None:
    route = plan_route(maps.detour_or_shortcut(), "S", "G", mode="any")
    assert route.eta_s(0.5) == pytest.approx(20.0 / 0.5 + 2 * 2.0, abs=0.05)
    assert route.eta_s(0.5, transfer_time_s=0.0) == pytest.approx(40.0, abs=0.05)
    with pytest.raises(ValueError, match="speed_mps must be positive"):
        route.eta_s(0.0)


def test_planner_is_cached_per_map_object() -> None:
    hospital = maps.parallel_bundle()
    assert planner_for(hospital) is planner_for(hospital)
    assert planner_for(hospital) is not planner_for(maps.parallel_bundle())


def test_bad_mode_is_refused() -> None:
    with pytest.raises(ValueError, match="mode must be 'towing' or 'any'"):
        plan_route(maps.parallel_bundle(), "A", "B", mode="fastest")  # type: ignore[arg-type]
