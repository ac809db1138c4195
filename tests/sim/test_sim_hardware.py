"""SimHardware implements the agent's Hardware protocol and exposes no ground truth."""

from __future__ import annotations

import inspect
import threading
import time
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest
from kinematic_world import corridor_map, drive

from protocol.geometry import Pose2D
from robot_agent.hardware import Hardware
from robot_agent.perception import FrameRef, SourcedFrame
from sim.camera_feed import FeedFrame
from sim.hardware import SimHardware
from sim.world import World, WorldError

START = Pose2D(6.0, 6.0, 0.0)


def agent_reads_the_clock(hw: Hardware) -> float:
    """Typed against the Protocol: mypy rejects SimHardware here if it drifts from it."""
    return hw.now_s()


def protocol_methods() -> dict[str, inspect.Signature]:
    return {
        name: inspect.signature(fn)
        for name, fn in inspect.getmembers(Hardware, inspect.isfunction)
        if not name.startswith("_")
    }


@pytest.fixture
def world() -> World:
    world = World(corridor_map(), seed=3)
    world.add_robot("r1", START)
    return world


def test_sim_hardware_satisfies_the_hardware_protocol(world: World) -> None:
    hw = SimHardware(world, "r1")
    assert agent_reads_the_clock(hw) == 0.0
    for name, signature in protocol_methods().items():
        assert inspect.signature(getattr(SimHardware, name)) == signature, name


def test_only_the_protocol_is_public(world: World) -> None:
    public = {n for n in dir(SimHardware(world, "r1")) if not n.startswith("_")}
    assert public == set(protocol_methods())


def test_unknown_robot_is_refused(world: World) -> None:
    with pytest.raises(WorldError, match=r"unknown robot 'r7' \(known: r1\)"):
        SimHardware(world, "r7")


def test_wheel_commands_are_validated_and_rate_limited(world: World) -> None:
    hw = SimHardware(world, "r1")
    with pytest.raises(ValueError, match=r"expected 4 finite wheel speeds"):
        hw.set_wheel_speeds(np.array([1.0, 2.0, 3.0]))
    with pytest.raises(ValueError, match=r"expected 4 finite wheel speeds"):
        hw.set_wheel_speeds(np.array([1.0, np.nan, 3.0, 4.0]))
    hw.set_wheel_speeds(np.array([10.0, 10.0, 10.0, 10.0]))
    world.step()
    np.testing.assert_allclose(hw.read_wheel_speeds(), [0.6] * 4)  # 60 rad/s^2 * 10 ms
    world.run(0.5)
    np.testing.assert_allclose(hw.read_wheel_speeds(), [10.0] * 4)
    assert hw.now_s() == pytest.approx(0.51)


def test_pose_reading_is_the_drifting_sensor_not_the_truth(world: World) -> None:
    hw = SimHardware(world, "r1")
    drive(world, "r1", (0.8, 0.0, 0.05), 25.0)
    reading = hw.read_pose()
    truth_c2 = world.truth.robot_pose("r1").compose(world.spec.pose_sensor.robot_T_c2())
    error_m = reading.g_T_c2.distance_to(truth_c2)
    assert 0.005 < error_m < 1.0  # it drifted, but it is a T265, not a random number
    assert reading.stamp_s == pytest.approx(hw.now_s())


def test_camera_frames_arrive_at_camera_hz_rendered_at_the_true_pose(world: World) -> None:
    hw = SimHardware(world, "r1")
    first = hw.read_camera()
    assert first is not None and first.image.shape == (480, 640, 3)
    assert first.image.dtype == np.uint8 and first.seq == 0
    assert hw.read_camera() is None  # nothing new yet
    seqs = []
    for _ in range(100):  # 1 s
        world.step()
        frame = hw.read_camera()
        if frame is not None:
            seqs.append(frame.seq)
    assert len(seqs) == 30 and seqs == list(range(1, 31))
    # a reader that falls behind gets the newest frame only
    world.run(0.2)
    frame = hw.read_camera()
    assert frame is not None and frame.seq == 36
    assert hw.read_camera() is None


def test_camera_frame_matches_a_direct_render(world: World) -> None:
    from sim.camera import CameraRenderer

    hw = SimHardware(world, "r1")
    frame = hw.read_camera()
    assert frame is not None
    seed = world.robot("r1").camera.seed
    direct = CameraRenderer(world.hospital, world.spec.camera, seed=seed).render(START, t_s=0.0)
    np.testing.assert_array_equal(frame.image, direct)


def test_a_frame_renders_once_for_readers_on_two_threads() -> None:
    calls: list[str] = []

    def render() -> np.ndarray:
        calls.append(threading.current_thread().name)
        time.sleep(0.02)  # long enough for the second reader to arrive meanwhile
        return np.full((3, 4, 3), 9, np.uint8)

    recipe = FrameRef("camera-1", None, None)  # type: ignore[arg-type]  # not sent anywhere
    frame = FeedFrame(render, recipe, stamp_s=0.5, seq=4)
    with ThreadPoolExecutor(max_workers=2) as pool:
        images = list(pool.map(lambda _: frame.image, range(2)))
    assert len(calls) == 1, calls
    assert images[0] is images[1] and images[0].shape == (3, 4, 3)
    assert frame.stamp_s == 0.5 and frame.seq == 4


def test_an_unread_frame_offers_its_recipe_elsewhere_until_it_renders_here(world: World) -> None:
    frame = SimHardware(world, "r1").read_camera()
    assert isinstance(frame, SourcedFrame)
    ref = frame.ref()
    assert ref is not None and ref.source_key == world.robot("r1").camera.recipe_key
    elsewhere = ref.source.open()(ref.handle)  # what another process renders from it
    np.testing.assert_array_equal(frame.image, elsewhere)
    assert frame.ref() is None  # rendered here now: its pixels are cheaper to send


def test_dock_and_battery_readings(world: World) -> None:
    hw = SimHardware(world, "r1")
    dock = hw.read_dock()
    assert not dock.stopper_closed and dock.expander_position_m == 0.0
    hw.command_expander("expand")
    world.run(1.0)
    assert hw.read_dock().expander_position_m == pytest.approx(0.05)
    battery = hw.read_battery()
    assert 0.99 < battery.state_of_charge < 1.0 and not battery.charging
