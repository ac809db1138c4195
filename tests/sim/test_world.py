"""World: population errors name the field, determinism per seed, events, ground truth."""

from __future__ import annotations

import math
from collections.abc import Callable

import pytest
from kinematic_world import corridor_map, docked_world, drive

from protocol.geometry import Pose2D
from sim.docking import DockOutcome
from sim.hardware import SimHardware
from sim.truth import MotionSample, MotionTracker
from sim.world import World, WorldError

START = Pose2D(10.0, 6.0, 0.0)


def test_unknown_model_names_the_model_and_the_catalog() -> None:
    world = World(corridor_map())
    with pytest.raises(
        WorldError, match=r"model_name: unknown wheelchair model 'deluxe'.*standard-18"
    ):
        world.place_wheelchair("deluxe", START)


def test_duplicate_and_off_floor_placements_are_refused() -> None:
    world = World(corridor_map())
    world.add_robot("r1", START)
    with pytest.raises(WorldError, match=r"robot_id: a robot 'r1' already exists"):
        world.add_robot("r1", START)
    with pytest.raises(WorldError, match=r"robot 'r2' at \(31.00, 6.00\) lies outside the floor"):
        world.add_robot("r2", Pose2D(31.0, 6.0, 0.0))
    world.place_wheelchair("standard-18", Pose2D(5.0, 5.0, 0.0), chair_id="c")
    with pytest.raises(WorldError, match=r"chair_id: a wheelchair 'c' already exists"):
        world.place_wheelchair("standard-18", Pose2D(6.0, 5.0, 0.0), chair_id="c")
    with pytest.raises(WorldError, match=r"occupant_mass_kg: 400.0 kg is outside"):
        world.place_wheelchair("standard-18", Pose2D(6.0, 5.0, 0.0), occupant_mass_kg=400.0)
    with pytest.raises(WorldError, match=r"robot_id: unknown robot 'r9' \(known: r1\)"):
        world.robot("r9")


def test_bad_world_settings_are_refused() -> None:
    with pytest.raises(WorldError, match=r"lighting: unknown preset 'disco'.*nominal"):
        World(corridor_map(), lighting="disco")  # type: ignore[arg-type]
    with pytest.raises(WorldError, match=r"camera_hz: 500.0 Hz must be in"):
        World(corridor_map(), camera_hz=500.0)
    with pytest.raises(WorldError, match=r"dt_s: 0.0 s is outside"):
        World(corridor_map(), dt_s=0.0)


def run_scripted(seed: int) -> tuple[Pose2D, Pose2D, list[float]]:
    world = World(corridor_map(), seed=seed)
    world.add_robot("r1", START)
    drive(world, "r1", (0.5, 0.1, 0.2), 3.0)
    drive(world, "r1", (0.2, -0.2, -0.4), 2.0)
    reading = SimHardware(world, "r1").read_pose().g_T_c2
    chair = world.place_wheelchair("standard-18", Pose2D(3.0, 3.0, 0.0))
    return world.truth.robot_pose("r1"), reading, [*world.wheelchair(chair).pose]


def test_same_seed_same_world_other_seed_other_noise_same_physics() -> None:
    a, b, c = run_scripted(1), run_scripted(1), run_scripted(2)
    assert a == b
    assert a[0] == c[0]  # the true motion does not depend on the seed
    assert a[1] != c[1]  # the pose sensor's drift and noise do
    # the as-built chair is the same for a seed (its manufacturing tolerance is seeded)
    seeded = [World(corridor_map(), seed=s) for s in (1, 1, 2)]
    chairs = [w.wheelchair(w.place_wheelchair("standard-18", START)).true_model for w in seeded]
    assert chairs[0] == chairs[1] != chairs[2]
    assert abs(chairs[0].caster_spacing_m - 0.40) <= 0.003


def test_two_robots_move_independently_and_events_name_their_robot() -> None:
    world = World(corridor_map())
    world.add_robot("a", Pose2D(5.0, 6.0, 0.0))
    world.add_robot("b", Pose2D(20.0, 6.0, math.pi))
    drive(world, "a", (0.5, 0.0, 0.0), 2.0)
    assert world.truth.robot_pose("b") == Pose2D(20.0, 6.0, -math.pi)  # yaw wrapped to [-pi, pi)
    assert world.truth.robot_pose("a").x_m > 5.5
    docked, _ = docked_world()
    assert all(e.robot_id == "r1" for e in docked.events)
    assert [type(e) for e in docked.drain_events()] == [DockOutcome]
    assert docked.events == []


def test_cross_track_error_is_signed_and_follows_the_reference_point() -> None:
    world = World(corridor_map())
    world.add_robot("r1", Pose2D(8.0, 6.12, 0.0))
    assert world.truth.cross_track_error_m("r1", "red") == pytest.approx(0.12)
    # the yellow lane turns left at (15, 3) with a 2 m arc and runs up x = 15
    world.add_robot("r2", Pose2D(14.9, 8.0, math.pi / 2))
    assert world.truth.cross_track_error_m("r2", "yellow") == pytest.approx(0.1)
    with pytest.raises(WorldError, match=r"lane_id: unknown lane 'blue'"):
        world.truth.cross_track_error_m("r1", "blue")
    towing, chair = docked_world()
    chair_y = towing.truth.chair_pose(chair).y_m
    assert towing.truth.cross_track_error_m("r1", "red") == pytest.approx(chair_y - 6.0)
    robot_err = towing.truth.cross_track_error_m("r1", "red", point="robot")
    assert robot_err == pytest.approx(0.0, abs=1e-9)


def test_lateral_acceleration_and_jerk_of_a_steady_turn() -> None:
    world = World(corridor_map())
    world.add_robot("r1", Pose2D(8.0, 6.0, 0.0))
    drive(world, "r1", (0.5, 0.0, 0.5), 3.0)
    motion = world.truth.motion("r1")
    assert motion.point == "robot" and not motion.towing
    assert motion.lateral_accel_mps2 == pytest.approx(0.25, rel=0.02)  # v omega
    assert abs(motion.longitudinal_accel_mps2) < 0.01
    # steady: the acceleration vector only turns, at omega: |j| = |a| omega = 0.125 m/s^3
    assert motion.jerk_mps3 == pytest.approx(0.125, rel=0.05)
    assert motion.speed_mps == pytest.approx(0.5)


def test_seat_motion_is_tracked_while_towing() -> None:
    world, _ = docked_world()
    drive(world, "r1", (0.4, 0.64 * 0.5, 0.5), 3.0)  # A c_w with c_w = (0.4, 0.5)
    motion = world.truth.motion("r1")
    assert motion.point == "seat" and motion.towing
    # the seat sits 0.21 m ahead of the axle on a rigid body turning at 0.5 rad/s about
    # the ICR on the axle line 0.8 m to the left: |a| = omega^2 * r, mostly inward
    r = math.hypot(0.8, 0.21)
    assert math.hypot(motion.lateral_accel_mps2, motion.longitudinal_accel_mps2) == pytest.approx(
        0.25 * r, rel=0.03
    )


def test_a_chair_can_leave_the_floor_but_not_from_a_robot_deck() -> None:
    world, chair = docked_world()
    with pytest.raises(WorldError, match=r"chair_id: wheelchair 'chair-1' is on a robot's deck"):
        world.remove_wheelchair(chair)
    parked = world.place_wheelchair("transport-compact", Pose2D(3.0, 3.0, 0.0))
    world.remove_wheelchair(parked)
    assert world.chair_ids == [chair]
    with pytest.raises(WorldError, match=r"unknown wheelchair 'chair-2' \(known: chair-1\)"):
        world.wheelchair(parked)


def _staircase(accel_of_t: Callable[[float], float], seconds: float) -> MotionSample:
    """A motor commanded at 50 Hz in a 100 Hz simulation: the speed changes every other step."""
    tracker, dt, v = MotionTracker(0.01), 0.01, 0.0
    for k in range(round(seconds / dt)):
        if k % 2 == 0:  # a new command: the speed it holds for 20 ms
            v += accel_of_t(k * dt) * 0.02
        tracker.update((v, 0.0), 0.0, "robot")
    return tracker.sample(seconds, chair_slip_mps=0.0, slip_integral_m=0.0, wheel_slip_mps=0.0)


def test_a_steady_acceleration_in_50_hz_steps_reads_as_no_jerk() -> None:
    motion = _staircase(lambda _t: 0.5, 1.0)
    assert motion.longitudinal_accel_mps2 == pytest.approx(0.5, rel=1e-6)
    assert motion.jerk_mps3 == pytest.approx(0.0, abs=1e-9)  # a low-pass read 9 m/s^3 here


def test_an_acceleration_ramp_in_50_hz_steps_reads_as_its_jerk() -> None:
    motion = _staircase(lambda t: 0.4 * t, 1.0)  # 0.4 m/s^3 for a second
    assert motion.jerk_mps3 == pytest.approx(0.4, rel=0.05)
    assert motion.longitudinal_accel_mps2 == pytest.approx(0.4 * (1.0 - 0.05), rel=0.05)
