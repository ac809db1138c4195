"""Generated floors: valid, drivable, deterministic, and as varied as the issue asks,
measured on twenty consecutive seeds by ``survey`` (the maps' geometry, not the
generator's own record)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from maps import DEMO_HOSPITAL
from maps.generate import GenerationFailed, generate_map, survey
from protocol.geometry import near_distances
from protocol.hospital_map import HospitalMap, load_map, parse_map
from routing.map_check import check_map

SEEDS = range(20)
# every class the issue names: arcs down to 0.4 m (and wide ones), corners of 45 to
# 135 deg both ways, bundles of one, two and three tapes, T-junctions and spurs,
# stations at lane ends and mid-lane facing both ways, chargers in a row, tags at some
# junctions and not at others, the three close colour pairs, every floor style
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


@pytest.fixture(scope="module")
def floors() -> dict[int, HospitalMap]:
    return {seed: parse_map(generate_map(seed), f"seed-{seed}") for seed in SEEDS}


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
    first = generate_map(4)
    assert generate_map(4) == first
    assert generate_map(5) != first
    assert generate_map(4, attempt=1) != first


@pytest.mark.parametrize(
    "size", [(26.0, 14.0), (14.0, 26.0), pytest.param((90.0, 50.0), marks=pytest.mark.slow)]
)
def test_a_floor_has_the_size_asked_for(size: tuple[float, float]) -> None:
    hospital = parse_map(generate_map(2, size_m=size), "sized")
    assert hospital.floor.size_m == size
    assert not check_map(hospital).errors


def test_a_size_out_of_range_is_refused_naming_the_limits() -> None:
    with pytest.raises(GenerationFailed, match=r"26\.\.120 m on its longer side .* got 10 x 30"):
        generate_map(0, size_m=(10.0, 30.0))


def test_the_survey_of_the_demo_hospital() -> None:
    s = survey(load_map(DEMO_HOSPITAL))
    assert s.max_bundle == 3 and s.floor_style == "light" and s.chargers_in_a_row == 1
    assert sorted(set(s.arc_radii_m)) == [1.5, 1.9, 2.0, 2.1]
    assert {abs(round(t)) for t in s.corner_turns_deg} == {90}
    assert s.t_junctions >= 3 and s.untagged_junctions == 0 and s.close_pairs == ()
