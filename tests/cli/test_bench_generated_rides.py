"""``towfleet bench rides --generated-maps K``: rides spread over K generated floors, with
each floor's figures and every failure's map seed."""

from __future__ import annotations

import json

import pytest

from cli.commands.map import generate_checked
from cli.main import main
from harness.rides.picks import pick_routable_ride, routable_rides
from maps.generate import DEFAULT_SIZE_M
from routing import plan_route


@pytest.mark.e2e
@pytest.mark.timeout(400)  # two complete rides side by side, as test_simulate_command's one
def test_rides_spread_over_two_generated_floors(capsys: pytest.CaptureFixture[str]) -> None:
    # the smallest floors, so two complete rides side by side stay short
    args = ["bench", "rides", "--generated-maps", "2", "--map-size", "26x14", "--count", "2",
            "--seed", "0", "--set", "waypoint_memory=true", "--json"]  # fmt: skip
    assert main(args) == 0
    captured = capsys.readouterr()
    out = json.loads(captured.out)
    assert out["rides"] == 2
    assert out["agent"] == {"paper": False, "set": {"waypoint_memory": "true"}}
    assert [(m["map_seed"], m["rides"]) for m in out["maps"]] == [(0, 1), (1, 1)]
    assert sum(m["completed"] for m in out["maps"]) == out["completed"]
    for figures in out["maps"]:
        assert 0.0 <= figures["success_rate"] <= 1.0
        assert all(f["map_seed"] == figures["map_seed"] for f in figures["failures"])
    assert len(out["failures"]) == out["rides"] - out["completed"]
    for failure in out["failures"]:
        assert {"seed", "map_seed", "reason"} <= set(failure) and failure["reason"]
    # ride 0 on floor 0, ride 1 on floor 1, each drawn from its floor's stations
    assert "map seed 0: 26 x 14 m" in captured.err and "map seed 1: 26 x 14 m" in captured.err
    for seed, map_seed in ((0, 0), (1, 1)):
        _, hospital, _ = generate_checked(map_seed, (26.0, 14.0))
        start, pickup, destination = pick_routable_ride(hospital, seed)
        assert f"seed {seed}: map seed {map_seed}: {start} -> {pickup} -> {destination}" in (
            captured.err
        )


def test_a_generated_floors_rides_are_ones_the_dispatcher_accepts() -> None:
    _, hospital, _ = generate_checked(3, DEFAULT_SIZE_M)
    rides = routable_rides(hospital)
    assert rides, "every generated floor has a ride"
    kinds = {s.name: s.kind for s in hospital.stations}
    for seed in range(20):
        start, pickup, destination = pick_routable_ride(hospital, seed)
        assert (kinds[start] in ("depot", "charger"), kinds[pickup], kinds[destination]) == (
            True,
            "pickup",
            "destination",
        )
        assert plan_route(hospital, pickup, destination, mode="towing").distance_m > 0
        assert (start, pickup, destination) in rides
    assert pick_routable_ride(hospital, 5) == pick_routable_ride(hospital, 5)
    assert len({pick_routable_ride(hospital, s)[1:] for s in range(20)}) > 1


def test_generated_maps_refuse_bad_arguments(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["bench", "rides", "--generated-maps", "0"]) == 2
    assert "--generated-maps must be at least 1" in capsys.readouterr().err
    assert main(["bench", "rides", "--generated-maps", "2", "--map", "floor.yaml"]) == 2
    assert "--map and --generated-maps exclude each other" in capsys.readouterr().err
    assert main(["bench", "rides", "--generated-maps", "1", "--map-size", "10x10"]) == 2
    assert "--map-size" in capsys.readouterr().err
    assert main(["bench", "rides", "--set", "no_such_setting=1"]) == 2
    assert "--set: unknown agent setting 'no_such_setting'" in capsys.readouterr().err
    assert main(["bench", "rides", "--set", "towing_speed_max_mps=fast"]) == 2
    assert "--set: towing_speed_max_mps" in capsys.readouterr().err
