"""The straight tape of the current image as the chair axle's cross-track and heading."""

from __future__ import annotations

import math

import numpy as np
import pytest

from protocol.geometry import Pose2D
from robot_agent.control.hitch import hitch_from_grip, straight_hitch
from robot_agent.control.image_line import StraightTapeView, axle_errors, fit_line


def test_the_fitted_line_runs_from_the_first_point_to_the_last() -> None:
    xs = np.linspace(0.3, 0.9, 7)
    outward = np.column_stack([xs, -0.02 + 0.1 * xs])
    line = fit_line(outward)
    assert line.yaw_rad == pytest.approx(math.atan(0.1), abs=1e-12)
    assert line.y_m == pytest.approx(-0.02 + 0.1 * line.x_m, abs=1e-12)
    assert fit_line(outward[::-1]).yaw_rad == pytest.approx(math.atan(0.1) - math.pi, abs=1e-12)
    with pytest.raises(ValueError, match="at least two points"):
        fit_line(outward[:1])


def _axle_errors_in_g(tape_y_m: float, chair: Pose2D, r_t_w: Pose2D) -> tuple[float, float]:
    """The errors from the tape y = tape_y_m (along +x in G) seen from the robot."""
    robot = chair.compose(r_t_w.inverse())
    on_tape = np.array([[1.0, tape_y_m], [2.0, tape_y_m]])
    seen = fit_line(robot.inverse().apply(on_tape))
    return axle_errors(seen, r_t_w)


@pytest.mark.parametrize("yaw_rad", [-0.1, 0.0, 0.05])
def test_the_axle_errors_are_the_chairs_in_g_for_any_grip(yaw_rad: float) -> None:
    chair = Pose2D(0.4, 0.03, yaw_rad)  # 3 cm left of the tape y = 0
    for r_t_w in (straight_hitch(0.6), hitch_from_grip(0.6, 0.45, 0.02, 0.07)):
        e, e_psi = _axle_errors_in_g(0.0, chair, r_t_w)
        assert e == pytest.approx(0.03, abs=1e-12)
        assert e_psi == pytest.approx(yaw_rad, abs=1e-12)
    e, _ = _axle_errors_in_g(0.05, chair, straight_hitch(0.6))
    assert e == pytest.approx(-0.02, abs=1e-12)  # the tape 5 cm left: the axle 2 cm right


def test_the_view_carries_the_last_tape_to_the_robot_frame_of_now() -> None:
    view = StraightTapeView(Pose2D(0.4, 0.0, 0.0))  # the camera 0.4 m ahead of R
    dt = 0.01
    assert view.line_now() is None
    for i in range(10):  # 0.5 m/s straight on: R is 5 cm on at 0.1 s
        view.advance(dt * (i + 1), np.array([0.5, 0.0, 0.0]), dt)
    # a frame stamped at 0.05 s (R 2.5 cm on) saw the tape 2 cm right, along x
    view.observe(0.05, np.array([[0.3, -0.02], [0.7, -0.02]]))
    line = view.line_now()
    assert line is not None
    assert line.x_m == pytest.approx(0.3 + 0.4 - 0.025, abs=1e-9)  # the nearest point
    assert line.y_m == pytest.approx(-0.02, abs=1e-9)
    for i in range(10, 20):  # then turning left at 0.2 rad/s for 0.1 s
        view.advance(dt * (i + 1), np.array([0.5, 0.0, 0.2]), dt)
    turned = view.line_now()
    assert turned is not None and turned.yaw_rad == pytest.approx(-0.02, abs=1e-9)
    view.observe(0.2, None)  # a frame without a straight tape: nothing to steer on
    assert view.line_now() is None
