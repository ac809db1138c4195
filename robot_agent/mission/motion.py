"""Body twists to wheel commands for the mission layer's own moves (docking, stops).

The lane follower drives the wheels itself while it runs; docking and undocking
moves are point-to-pose steps (``robot_agent.control.point_to_pose``) whose
twist goes through the same mecanum inverse kinematics and uniform saturation.
"""

from __future__ import annotations

import numpy as np

from protocol.geometry import FloatArray
from protocol.robot import MecanumSpec
from robot_agent.control.mecanum import saturate_twist
from robot_agent.hardware import Hardware

ZERO_WHEELS = np.zeros(4)


class Drive:
    """Sends body twists (vx_mps, vy_mps, wz_radps) in R to the wheels."""

    def __init__(self, hardware: Hardware, spec: MecanumSpec) -> None:
        self._hw = hardware
        self._spec = spec

    def twist(self, twist: FloatArray) -> FloatArray:
        """Omega = M xdot_R, scaled uniformly so no wheel exceeds its limit; returns Omega."""
        command = saturate_twist(np.asarray(twist, dtype=np.float64), self._spec)
        self._hw.set_wheel_speeds(command.wheel_radps)
        return command.wheel_radps

    def stop(self) -> None:
        """Zero every wheel at once (the motor controllers brake at their own limit)."""
        self._hw.set_wheel_speeds(ZERO_WHEELS)
