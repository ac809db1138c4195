"""A T265-like pose sensor: ``G_T_C2`` at ``rate_hz`` that drifts with distance driven.

The T265 is visual-inertial odometry: it integrates its own motion, so its
errors accumulate. The model does the same. Every physics step the true motion
of C2, delta = (G_T_C2_prev)^-1 G_T_C2, is measured with an error whose variance
grows with the step's path length ds:

    delta_meas = delta + (n_x, n_y, n_yaw),  n_x, n_y ~ N(0, drift_per_m^2 ds),
                                             n_yaw    ~ N(0, yaw_drift_rad_per_m^2 ds)

and the estimate is composed, est <- est * delta_meas. The position error is a
random walk (std drift_per_m * sqrt(d) after d metres) plus the lever arm of the
yaw random walk, which grows like d^1.5: the paper's pre/post-intersection
drift (Sec. 4). At rest nothing accumulates. Each published reading adds white
noise (position_noise_m, yaw_noise_rad) on top of the estimate, not into it.

The estimate is anchored to G at start-up (the pose the robot was added at); the
agent corrects its own estimate from the floor, the sensor is never re-anchored.
"""

from __future__ import annotations

import math
import random

from protocol.geometry import Pose2D, wrap_angle
from protocol.robot import PoseSensorSpec
from robot_agent.hardware import PoseReading
from sim.robot_body import Pose, compose, relative


class PoseSensor:
    """Dead-reckoning pose of the sensor frame C2 mounted at ``spec.robot_T_c2()``."""

    def __init__(self, spec: PoseSensorSpec, robot_pose: Pose, *, seed: int, t_s: float = 0.0):
        self.spec = spec
        mount = spec.robot_T_c2()
        self._robot_T_c2: Pose = (mount.x_m, mount.y_m, mount.yaw_rad)
        self._rng = random.Random(seed)
        self._true: Pose = compose(robot_pose, self._robot_T_c2)
        self._estimate: Pose = self._true
        self._period_s = 1.0 / spec.rate_hz
        self._next_sample_s = t_s
        self.path_m = 0.0  # distance C2 travelled
        self.reading = self._sample(t_s)

    def update(self, robot_pose: Pose, t_s: float) -> None:
        """Account for the motion since the last call; publish a reading if one is due."""
        true = compose(robot_pose, self._robot_T_c2)
        dx, dy, dyaw = relative(self._true, true)
        self._true = true
        ds = math.hypot(dx, dy)
        if ds > 0.0:
            self.path_m += ds
            root_ds = math.sqrt(ds)
            gauss = self._rng.gauss
            sigma_p = self.spec.drift_per_m * root_ds
            measured = (
                dx + gauss(0.0, sigma_p),
                dy + gauss(0.0, sigma_p),
                dyaw + gauss(0.0, self.spec.yaw_drift_rad_per_m * root_ds),
            )
            self._estimate = compose(self._estimate, measured)
        if t_s + 1e-12 >= self._next_sample_s:
            self.reading = self._sample(t_s)

    def _sample(self, t_s: float) -> PoseReading:
        # never schedule into the past: a rate above the step rate gives one reading a step
        self._next_sample_s = max(self._next_sample_s + self._period_s, t_s)
        gauss = self._rng.gauss
        x, y, yaw = self._estimate
        noisy = Pose2D(
            x + gauss(0.0, self.spec.position_noise_m),
            y + gauss(0.0, self.spec.position_noise_m),
            wrap_angle(yaw + gauss(0.0, self.spec.yaw_noise_rad)),
        )
        return PoseReading(g_T_c2=noisy, stamp_s=t_s)

    def estimate_error(self) -> tuple[float, float]:
        """Ground truth for tests and reports: (position error m, yaw error rad) of the
        estimate (without the white read-out noise)."""
        ex, ey, eyaw = relative(self._true, self._estimate)
        return math.hypot(ex, ey), abs(eyaw)
