"""Generated floors: valid, drivable, deterministic, and as varied as the issue asks,
measured on twenty consecutive seeds by ``survey`` (the maps' geometry, not the
generator's own record). The towing search faces their stations and marks their
turn-arounds (``orient_for_towing``), as ``towfleet map generate`` has it do."""

from __future__ import annotations

import itertools
import math
from collections.abc import Sequence

import numpy as np
import pytest

from maps import DEMO_HOSPITAL
from maps.generate import GenerationFailed, generate_map, survey
from protocol.geometry import near_distances, wrap_angle
from protocol.hospital_map import HospitalMap, Turnaround, load_map, parse_map
from routing import RoutePlanner
from routing.map_check import check_map
from routing.orientation import Orientation, orient_for_towing

SEEDS = range(20)
# every class the issue names: arcs down to 0.4 m (and wide ones), corners of 45 to
# 135 deg both ways, bundles of one, two and three tapes, T-junctions and spurs,
# stations at lane ends and mid-lane facing both ways, chargers in a row, a marked
# turn-around, tags at some junctions and not at others, the three close colour pairs,
# every floor style
CLASSES = {
    "arc-tight",
    "arc-wide",
    "corner-45",
    "corner-90",
    "corner-135",
    "corner-left",
    "corner-right",
    "bundle-1",
    "bundle-2",
    "bundle-3",
    "t-junction",
    "spur",
    "station-at-end",
    "station-mid-along",
    "station-mid-against",
    "chargers-in-a-row",
    "turn-around",
    "tags-present",
    "tags-missing",
    "close-red-orange",
    "close-blue-purple",
    "close-green-teal",
    "floor-light",
    "floor-dark",
    "floor-checkered",
    "floor-speckled",
}


class Advisor:
    """``orient_for_towing``, keeping every piece of advice it gives the generator."""

    def __init__(self) -> None:
        self.advice: list[Orientation] = []

    def __call__(self, hospital: HospitalMap, sites: Sequence[Turnaround]) -> Orientation:
        self.advice.append(orient_for_towing(hospital, sites))
        return self.advice[-1]


@pytest.fixture(scope="module")
def advisors() -> dict[int, Advisor]:
    return {seed: Advisor() for seed in SEEDS}


@pytest.fixture(scope="module")
def floors(advisors: dict[int, Advisor]) -> dict[int, HospitalMap]:
    return {
        seed: parse_map(generate_map(seed, orient=advisors[seed]), f"seed-{seed}") for seed in SEEDS
    }


@pytest.mark.slow
def test_twenty_seeds_pass_the_map_check_at_their_first_draw(
    floors: dict[int, HospitalMap],
) -> None:
    for seed, hospital in floors.items():
        report = check_map(hospital)
        assert not report.errors, (seed, report.lines())
        assert not [p for p in report.warnings if p.rule == "unreachable-station"], seed
        kinds = {st.kind for st in hospital.stations}
        assert kinds == {"pickup", "destination", "charger", "depot"}, seed


@pytest.mark.slow
def test_the_towing_search_serves_every_ride_of_every_draft(
    floors: dict[int, HospitalMap], advisors: dict[int, Advisor]
) -> None:
    # right by construction: no draw is thrown away because a ride found no route
    for seed in floors:
        assert [a.unserved for a in advisors[seed].advice] == [()], seed


@pytest.mark.slow
def test_a_turnaround_is_marked_only_where_a_ride_needs_it(
    floors: dict[int, HospitalMap],
) -> None:
    marked = {seed: h for seed, h in floors.items() if h.turnarounds}
    assert len(marked) >= 3, sorted(marked)
    for seed, hospital in marked.items():
        planner = RoutePlanner(hospital)
        used = {
            turn.area
            for a in hospital.stations
            if a.kind == "pickup"
            for b in hospital.stations
            if b.kind == "destination"
            for turn in planner.plan(a.name, b.name, mode="towing").turnarounds
        }
        assert used == set(range(len(hospital.turnarounds))), seed
        bare = check_map(hospital.model_copy(update={"turnarounds": []}))
        assert {p.rule for p in bare.errors} == {"towing-yaw"}, seed


@pytest.mark.slow
def test_twenty_seeds_cover_every_class(floors: dict[int, HospitalMap]) -> None:
    found = set().union(*(survey(h).classes() for h in floors.values()))
    assert found >= CLASSES, sorted(CLASSES - found)
    radii = [r for h in floors.values() for r in survey(h).arc_radii_m]
    turns = [abs(t) for h in floors.values() for t in survey(h).corner_turns_deg]
    assert 0.4 <= min(radii) <= 0.5 and 2.5 <= max(radii) <= 3.0
    assert 45.0 <= min(turns) <= 55.0 and 125.0 <= max(turns) <= 135.0


@pytest.mark.slow
def test_tapes_never_touch_and_keep_clear_of_the_walls(floors: dict[int, HospitalMap]) -> None:
    for seed, hospital in floors.items():
        for a, b in itertools.combinations(hospital.lanes, 2):
            gap = float(near_distances(a.centreline[::2], b.centreline, 0.3).min())
            assert gap >= 0.095, (seed, a.id, b.id, gap)
        for lane in hospital.lanes:
            pts = lane.centreline[::5]
            for wall in hospital.walls:
                assert _wall_distance(pts, np.array(wall.points)) >= 0.45, (seed, lane.id)


def _wall_distance(points: np.ndarray, wall: np.ndarray) -> float:
    best = np.inf
    for a, b in itertools.pairwise(wall):
        t = np.clip((points - a) @ (b - a) / float((b - a) @ (b - a)), 0.0, 1.0)
        best = min(best, float(np.hypot(*(a + t[:, None] * (b - a) - points).T).min()))
    return float(best)


def test_a_seed_always_gives_the_same_floor_and_seeds_differ() -> None:
    first = generate_map(4, orient=orient_for_towing)
    assert generate_map(4, orient=orient_for_towing) == first
    assert generate_map(5, orient=orient_for_towing) != first
    assert generate_map(4, orient=orient_for_towing, attempt=1) != first


@pytest.mark.parametrize(
    "size", [(26.0, 14.0), (14.0, 26.0), pytest.param((90.0, 50.0), marks=pytest.mark.slow)]
)
def test_a_floor_has_the_size_asked_for(size: tuple[float, float]) -> None:
    hospital = parse_map(generate_map(2, orient=orient_for_towing, size_m=size), "sized")
    assert hospital.floor.size_m == size
    assert not check_map(hospital).errors


def test_the_generator_follows_the_advice_it_is_handed() -> None:
    def turn_lobby_1_and_mark_every_site(
        hospital: HospitalMap, sites: Sequence[Turnaround]
    ) -> Orientation:
        return Orientation(("lobby-1",), tuple(range(len(sites))), ())

    advised = parse_map(generate_map(2, orient=turn_lobby_1_and_mark_every_site), "advised")
    plain = parse_map(generate_map(2, orient=orient_for_towing), "plain")
    turned, before = advised.station("lobby-1").pose, plain.station("lobby-1").pose
    assert (turned.x, turned.y) == (before.x, before.y)
    assert abs(wrap_angle(turned.yaw_rad - before.yaw_rad)) == pytest.approx(math.pi, abs=1e-5)
    # its tag lies ahead of the turned pose, where the docked robot's camera looks
    ahead = np.array([turned.x, turned.y]) + 0.9 * np.array(
        [math.cos(turned.yaw_rad), math.sin(turned.yaw_rad)]
    )
    tags = np.array([[f.x, f.y] for f in advised.fiducials])
    assert float(np.hypot(*(tags - ahead).T).min()) < 0.5
    # seed 2's cardiology and radiology tapes leave the bundle: a site before each, all
    # marked here; the towing search marks the one that serves both
    assert len(advised.turnarounds) == 2 and len(plain.turnarounds) == 1
    assert plain.turnarounds[0] in advised.turnarounds


def test_a_size_out_of_range_is_refused_naming_the_limits() -> None:
    with pytest.raises(GenerationFailed, match=r"26\.\.120 m on its longer side .* got 10 x 30"):
        generate_map(0, orient=orient_for_towing, size_m=(10.0, 30.0))


def test_the_survey_of_the_demo_hospital() -> None:
    s = survey(load_map(DEMO_HOSPITAL))
    assert s.max_bundle == 3 and s.floor_style == "light" and s.chargers_in_a_row == 1
    assert sorted(set(s.arc_radii_m)) == [1.5, 1.9, 2.0, 2.1]
    assert {abs(round(t)) for t in s.corner_turns_deg} == {90}
    assert s.t_junctions >= 3 and s.untagged_junctions == 0 and s.close_pairs == ()
