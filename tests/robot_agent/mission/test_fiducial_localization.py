"""Floor fiducials re-anchor the drifting pose: fits, fixes, gating, missing tags, a long route."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
from mission_kit import drive_polyline, without_tags

from protocol.agent_link import NodePosition, OrderNode
from protocol.geometry import Pose2D
from protocol.hospital_map import HospitalMap, load_map
from robot_agent.mission.confirmation import NodeConfirmer
from robot_agent.mission.fiducials import fit_rigid
from robot_agent.mission.localization import Localization
from robot_agent.mission.settings import MissionSettings
from sim.hardware import SimHardware
from sim.world import World

DEMO = Path(__file__).resolve().parents[3] / "maps" / "demo_hospital.yaml"


@pytest.fixture(scope="module")
def demo() -> HospitalMap:
    return load_map(DEMO)


def moved_tag(hospital: HospitalMap, tag_id: int, dx_m: float) -> HospitalMap:
    return hospital.model_copy(
        update={
            "fiducials": [
                f.model_copy(update={"x": f.x + dx_m}) if f.id == tag_id else f
                for f in hospital.fiducials
            ]
        }
    )


def test_rigid_fit_recovers_a_pose_and_reports_the_residual() -> None:
    square = np.array([[-1.0, 1.0], [1.0, 1.0], [1.0, -1.0], [-1.0, -1.0]]) * 0.075
    truth = Pose2D(0.61, -0.22, math.radians(37.0))
    pose, residual = fit_rigid(square, truth.apply(square))
    assert pose.distance_to(truth) < 1e-12 and abs(pose.yaw_rad - truth.yaw_rad) < 1e-12
    assert residual < 1e-12
    bent = truth.apply(square) + np.array([[0.01, 0.0], [0.0, 0.0], [0.0, 0.0], [0.0, 0.0]])
    assert fit_rigid(square, bent)[1] > 0.004


def station_fix(
    floor: HospitalMap,
    agent_map: HospitalMap,
    station: str,
    error: Pose2D,
    settings: MissionSettings | None = None,
):
    """A robot 0.2 m short of a station's docking pose whose estimate is off by ``error``."""
    world = World(floor, seed=3, camera_hz=15.0)
    world.add_robot("r1", agent_map.station(station).pose.pose().compose(Pose2D(-0.2, 0.0, 0.0)))
    hw = SimHardware(world, "r1")
    # the estimate is off by ``error``, and knows it is uncertain by about that much
    loc = Localization(agent_map, world.spec, settings or MissionSettings(initial_sigma_m=0.08))
    loc.update_pose(hw.read_pose())
    loc.g_T_o = error
    world.step()
    loc.update_pose(hw.read_pose())
    frame = hw.read_camera()
    assert frame is not None
    return world, loc, loc.process_frame(frame)


@pytest.mark.slow
def test_a_station_tag_pulls_a_wrong_estimate_onto_the_truth(demo: HospitalMap) -> None:
    world, loc, fixes = station_fix(demo, demo, "cardiology-2", Pose2D(0.06, -0.04, 0.0))
    assert [(f.tag_id, f.accepted) for f in fixes] == [(12, True)]
    assert fixes[0].innovation_m == pytest.approx(math.hypot(0.06, 0.04), abs=0.015)
    error = loc.robot_pose.distance_to(world.truth.robot_pose("r1"))
    assert error < 0.02  # from 7.2 cm to under 2 cm in one fix
    assert loc.seen_near((41.5, 9.0), radius_m=1.5, since_s=0.0) == 12


@pytest.mark.slow
def test_a_moved_tag_is_gated_out_and_does_not_pull_the_estimate(demo: HospitalMap) -> None:
    floor = moved_tag(demo, 12, 0.15)  # someone re-laid tag 12 15 cm off its mapped place
    wide = MissionSettings(tag_roi_margin_px=90)  # search far enough around to find it
    world, loc, fixes = station_fix(floor, demo, "cardiology-2", Pose2D(0.01, 0.0, 0.0), wide)
    assert [(f.tag_id, f.accepted) for f in fixes] == [(12, False)]
    assert fixes[0].innovation_m == pytest.approx(0.15, abs=0.03)
    assert loc.robot_pose.distance_to(world.truth.robot_pose("r1")) < 0.015  # untouched


def long_route(demo: HospitalMap) -> np.ndarray:
    """The yellow cardiology lane driven backwards: 64 m, two arcs, 13 tags beside it."""
    return demo.lane("yellow-cardiology").centreline[::-1][200:]


def drive_and_track(floor: HospitalMap, agent_map: HospitalMap, *, tags: bool):
    """Drive the long route; returns (position errors along it, final error, localisation)."""
    path = long_route(agent_map)
    start_yaw = math.atan2(*(path[5] - path[0])[::-1])
    world = World(floor, seed=11, camera_hz=15.0)
    world.add_robot("r1", Pose2D(float(path[0, 0]), float(path[0, 1]), start_yaw))
    hw = SimHardware(world, "r1")
    loc = Localization(agent_map, world.spec, MissionSettings(tags_enabled=tags))
    errors: list[float] = []

    def tick() -> None:
        loc.update_pose(hw.read_pose())
        if loc.expected_tags():
            frame = hw.read_camera()  # the camera renders only when there is a tag to find
            if frame is not None:
                loc.process_frame(frame)
        errors.append(loc.robot_pose.distance_to(world.truth.robot_pose("r1")))

    drive_polyline(world, "r1", path, on_tick=tick)
    return np.array(errors), errors[-1], loc


@pytest.fixture(scope="module")
def dead_reckoning(demo: HospitalMap):
    return drive_and_track(demo, demo, tags=False)


@pytest.fixture(scope="module")
def tracked(demo: HospitalMap):
    return drive_and_track(demo, demo, tags=True)


@pytest.mark.e2e
def test_tags_make_a_measurable_difference_over_a_long_route(demo, dead_reckoning, tracked) -> None:
    dr_errors, dr_final, _ = dead_reckoning
    errors, final, loc = tracked
    accepted = [f for f in loc.fixes if f.accepted]
    assert len({f.tag_id for f in accepted}) >= 8
    assert dr_final > 0.10  # 64 m of T265 drift alone
    rms, dr_rms = float(np.sqrt(np.mean(errors**2))), float(np.sqrt(np.mean(dr_errors**2)))
    assert final < 0.06  # 3.4 m past the last tag (lobby-1's), against 0.1+ m without tags
    assert rms < 0.04 and rms < 0.25 * dr_rms, (rms, dr_rms)
    assert not loc.missing


def transfer_node(xy: tuple[float, float]) -> OrderNode:
    return OrderNode(
        node_id="t1",
        sequence_id=2,
        kind="transfer",
        position=NodePosition(x_m=xy[0], y_m=xy[1], lane_id="yellow-cardiology", s_m=0.0),
    )


@pytest.mark.e2e
def test_a_node_is_confirmed_by_the_nearest_tag_seen_on_its_approach(demo, tracked) -> None:
    _, _, loc = tracked
    seen = [f for f in demo.fiducials if f.id in loc.seen]
    # the two closest tags that gave fixes: any third one is at least d from both
    pairs = [
        (math.hypot(q.x - p.x, q.y - p.y), p, q) for i, p in enumerate(seen) for q in seen[i + 1 :]
    ]
    d, a, b = min(pairs, key=lambda pair: pair[0])
    near_b = (a.x + 0.6 * (b.x - a.x), a.y + 0.6 * (b.y - a.y))  # 0.4 d from b, 0.6 d from a
    confirmer = NodeConfirmer(loc, radius_m=d)  # both tags within the radius
    check = confirmer.reached(transfer_node(near_b), since_s=0.0, t_s=last_fix_s(loc))
    assert (check.node_id, check.kind, check.tag_id, check.confirmed) == (
        "t1",
        "transfer",
        b.id,
        True,
    )
    # only a within the radius: a confirms, however near b is
    only_a = NodeConfirmer(loc, radius_m=0.5 * d)
    assert only_a.reached(transfer_node((a.x, a.y)), since_s=0.0, t_s=0.0).tag_id == a.id
    # no tag within the radius, or none seen since the approach began: unconfirmed
    tight = NodeConfirmer(loc, radius_m=0.3 * d)
    assert tight.reached(transfer_node(near_b), since_s=0.0, t_s=0.0).tag_id is None
    late = last_fix_s(loc) + 1.0
    assert confirmer.reached(transfer_node(near_b), since_s=late, t_s=late).tag_id is None
    assert [c.confirmed for c in confirmer.checks] == [True, False]


def last_fix_s(loc: Localization) -> float:
    """The stamp of the last accepted fix."""
    return max(loc.seen.values())


@pytest.mark.slow
def test_a_rejected_fix_does_not_confirm_its_node(demo: HospitalMap) -> None:
    floor = moved_tag(demo, 12, 0.15)
    wide = MissionSettings(tag_roi_margin_px=90)
    _, loc, fixes = station_fix(floor, demo, "cardiology-2", Pose2D(0.01, 0.0, 0.0), wide)
    assert [(f.tag_id, f.accepted) for f in fixes] == [(12, False)]
    station = demo.station("cardiology-2").pose
    check = NodeConfirmer(loc, radius_m=1.5).reached(
        transfer_node((station.x, station.y)), since_s=0.0, t_s=1.0
    )
    assert check.tag_id is None and not check.confirmed


@pytest.mark.e2e
def test_missing_tags_are_reported_and_the_rest_still_anchor_the_pose(demo, dead_reckoning) -> None:
    gone = {22, 26, 2}  # two corridor tags and lobby-3's peeled off
    errors, final, loc = drive_and_track(without_tags(demo, gone), demo, tags=True)
    assert gone <= loc.missing
    assert all(f.tag_id not in gone for f in loc.fixes)
    assert final < 0.10 < dead_reckoning[1]
    rms = float(np.sqrt(np.mean(errors**2)))
    assert rms < 0.5 * float(np.sqrt(np.mean(dead_reckoning[0] ** 2)))


@pytest.mark.slow
def test_a_lost_estimate_finds_a_tag_anywhere_in_the_frame(demo: HospitalMap) -> None:
    # 45 cm off and unsure of it: the tag is not where the estimate would look for it
    settings = MissionSettings(initial_sigma_m=0.3)
    world, loc, fixes = station_fix(demo, demo, "cardiology-2", Pose2D(0.0, 0.45, 0.0), settings)
    frames = 1
    while not fixes and frames < 12:
        for _ in range(7):
            world.step()
        loc.update_pose(SimHardware(world, "r1").read_pose())
        frame = SimHardware(world, "r1").read_camera()
        assert frame is not None
        fixes = loc.process_frame(frame)
        frames += 1
    assert [(f.tag_id, f.accepted) for f in fixes] == [(12, True)]
    assert loc.robot_pose.distance_to(world.truth.robot_pose("r1")) < 0.03
