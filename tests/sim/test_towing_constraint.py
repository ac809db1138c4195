"""Towing: A c_w twists do not slip, sideways pushes slip and eventually tear the coupling."""

from __future__ import annotations

import math

import numpy as np
import pytest
from kinematic_world import docked_world, drive

from protocol.robot import WHEELCHAIR_CATALOG, MecanumSpec
from sim.mecanum import MecanumKinematics
from sim.towing import (
    CouplingFault,
    constraint_row,
    min_slip_metric_inv,
    project_twist,
    towing_allocation,
)


@pytest.mark.parametrize("l_v", [0.58, 0.64, 0.73])
@pytest.mark.parametrize("c_w", [(0.5, 0.0), (0.4, 0.6), (-0.2, -1.0), (0.0, 0.8)])
def test_a_c_w_twist_has_no_slip_and_is_left_alone(l_v: float, c_w: tuple[float, float]) -> None:
    twist = towing_allocation(l_v) @ np.array(c_w)
    w_inv = min_slip_metric_inv(MecanumKinematics(MecanumSpec()))
    projected, slip = project_twist(tuple(twist), constraint_row((-l_v, 0.0, 0.0)), w_inv)
    assert abs(slip) < 1e-12
    np.testing.assert_allclose(projected, twist, atol=1e-12)


def test_projection_is_the_least_wheel_slip_admissible_twist() -> None:
    kin = MecanumKinematics(MecanumSpec())
    g = constraint_row((-0.64, 0.01, 0.02))
    wanted = (0.3, 0.25, -0.4)
    projected, slip = project_twist(wanted, g, min_slip_metric_inv(kin))
    assert np.dot(g, projected) == pytest.approx(0.0, abs=1e-12)
    assert slip == pytest.approx(np.dot(g, wanted))
    best = np.linalg.norm(kin.m @ (np.array(projected) - wanted))
    # any other admissible twist (projected + a null-space step of g) makes the wheels slip more
    basis = np.linalg.svd(np.array([g]))[2][1:]
    for step in np.random.default_rng(0).normal(scale=0.2, size=(200, 2)):
        other = np.array(projected) + step @ basis
        assert np.linalg.norm(kin.m @ (other - wanted)) >= best - 1e-12


def admissible_twist(r_T_w: tuple[float, float, float], v_x: float, w_z: float) -> np.ndarray:
    """A c_w for the chair's exact relative pose: vy solves g . t = 0 (Eq. 1)."""
    g = constraint_row(r_T_w)
    return np.array([v_x, -(g[0] * v_x + g[2] * w_z) / g[1], w_z])


@pytest.mark.parametrize("model", ["standard-18", "bariatric-22"])
def test_docked_a_c_w_twist_has_zero_slip_and_no_axle_side_motion(model: str) -> None:
    world, chair_id = docked_world(model)
    coupling = world.robot("r1").coupling
    assert coupling is not None
    px, py, phi = coupling.r_T_w
    true_l_v = world.wheelchair(chair_id).true_model.l_v_m
    assert px == pytest.approx(-true_l_v, abs=0.003) and abs(py) < 0.003 and abs(phi) < 0.01
    twist = admissible_twist(coupling.r_T_w, 0.5, 0.4)
    drive(world, "r1", (twist[0], twist[1], twist[2]), 1.0)  # wheels settle on the command
    chair = world.wheelchair(chair_id)
    worst_slip = worst_lateral_mps = 0.0
    for _ in range(200):
        before = chair.pose
        world.step()
        after = chair.pose
        # a chord of the W origin's arc is perpendicular to the radius at mid-step
        heading = before[2] + math.remainder(after[2] - before[2], 2 * math.pi) / 2
        dx, dy = after[0] - before[0], after[1] - before[1]
        lateral = -math.sin(heading) * dx + math.cos(heading) * dy
        worst_lateral_mps = max(worst_lateral_mps, abs(lateral) / world.dt_s)
        worst_slip = max(worst_slip, abs(world.truth.motion("r1").chair_slip_mps))
    assert worst_slip < 1e-9
    assert worst_lateral_mps < 1e-9
    assert world.truth.towed_chair("r1") == chair_id
    assert world.truth.motion("r1").speed_mps > 0.4  # it really moved


def test_catalog_l_v_tows_without_disengaging() -> None:
    """The agent only knows the catalog l_v; the as-built chair differs by mm: tolerable."""
    world, chair_id = docked_world(seed=4)
    twist = towing_allocation(WHEELCHAIR_CATALOG["standard-18"].l_v_m) @ np.array([0.6, 0.5])
    drive(world, "r1", (twist[0], twist[1], twist[2]), 10.0)
    assert not any(isinstance(e, CouplingFault) for e in world.events)
    assert abs(world.truth.motion("r1").chair_slip_mps) < 0.01
    assert world.truth.towed_chair("r1") == chair_id


def test_sideways_push_slips_then_disengages_and_leaves_the_chair() -> None:
    world, chair_id = docked_world()
    drive(world, "r1", (0.0, 0.2, 0.0), 0.2)
    motion = world.truth.motion("r1")
    assert motion.chair_slip_mps > 0.1
    drive(world, "r1", (0.0, 0.2, 0.0), 2.0)
    faults = [e for e in world.events if isinstance(e, CouplingFault)]
    assert len(faults) == 1, world.events
    assert faults[0].chair_id == chair_id and "sideways" in faults[0].reason
    assert faults[0].t_s < world.t_s - 1.0  # tore within about half a second
    assert world.truth.towed_chair("r1") is None
    chair_left = world.truth.chair_pose(chair_id)
    robot_before = world.truth.robot_pose("r1")
    drive(world, "r1", (0.3, 0.0, 0.0), 1.0)
    assert world.truth.chair_pose(chair_id) == chair_left  # stays behind
    assert world.truth.robot_pose("r1").distance_to(robot_before) > 0.2  # robot goes on alone


def test_slow_sustained_slip_below_the_limit_does_not_disengage() -> None:
    world, _ = docked_world()
    # 0.04 m/s of sideways push settles the leaky integral at 0.08 m < 0.10 m
    drive(world, "r1", (0.0, 0.04, 0.0), 20.0)
    assert not any(isinstance(e, CouplingFault) for e in world.events)
    assert world.truth.motion("r1").slip_integral_m < 0.1


def test_towing_a_braked_chair_skids_and_tears_loose() -> None:
    world, chair_id = docked_world()
    world.wheelchair(chair_id).brakes_on = True  # someone set the parking brake
    twist = towing_allocation(WHEELCHAIR_CATALOG["standard-18"].l_v_m) @ np.array([0.3, 0.0])
    drive(world, "r1", (twist[0], twist[1], twist[2]), 3.0)
    faults = [e for e in world.events if isinstance(e, CouplingFault)]
    assert len(faults) == 1 and "braked main wheels" in faults[0].reason


@pytest.mark.parametrize("l_v", [0.58, 0.71])
def test_the_agents_towing_allocation_is_admissible_in_the_simulator(l_v: float) -> None:
    """The agent's A must give zero slip under the simulator's constraint (Eq. 1)."""
    from robot_agent.control.allocation import allocation_matrix, towing_twist

    np.testing.assert_allclose(allocation_matrix(l_v), towing_allocation(l_v))
    twist = towing_twist(0.6, -0.45, l_v)
    assert abs(np.dot(constraint_row((-l_v, 0.0, 0.0)), twist)) < 1e-12
