"""``SimHardware``: the simulator's implementation of ``robot_agent.hardware.Hardware``.

It is the only object an agent gets. It reads what a real robot's sensors
would report (the camera frame rendered at the true pose, the depth camera's range
profile of the chairs in view, the drifting T265 pose, encoder wheel speeds, the dock's switch and load cells, the battery
gauge) and forwards commands to the simulated motors and Expander. It holds
the world privately and offers nothing else: no true pose, no lane, no slip.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import NDArray

from robot_agent.hardware import (
    BatteryReading,
    CameraFrame,
    DockSensors,
    ExpanderCommand,
    PoseReading,
    RangeProfile,
    RangerReading,
)
from sim.world import World


class SimHardware:
    """One simulated robot, as its agent sees it."""

    __slots__ = ("_robot", "_robot_id", "_world")

    def __init__(self, world: World, robot_id: str) -> None:
        self._world = world
        self._robot = world.robot(robot_id)  # raises WorldError naming the unknown id
        self._robot_id = robot_id

    def __repr__(self) -> str:
        return f"SimHardware(robot_id={self._robot_id!r})"

    def now_s(self) -> float:
        """Simulated time (the world's fixed-step clock)."""
        return self._world.t_s

    def read_camera(self) -> CameraFrame | None:
        """The newest frame not yet returned (30 Hz by default), or None."""
        return self._robot.camera.read()

    def read_pose(self) -> PoseReading:
        """The T265's newest ``G_T_C2`` reading (it drifts with distance)."""
        return self._robot.pose_sensor.reading

    def read_range_profile(self) -> RangeProfile:
        """The depth camera's newest frame (30 Hz) as a range profile, with its noise."""
        return self._world.range_profile(self._robot_id)

    def read_rangers(self) -> RangerReading:
        """The flank rangers' newest readings (10 Hz), with their noise."""
        return self._world.ranger_reading(self._robot_id)

    def read_wheel_speeds(self) -> NDArray[np.float64]:
        """Encoder wheel speeds (rad/s), order 1 FL, 2 FR, 3 RL, 4 RR."""
        return np.array(self._robot.body.wheel_radps, dtype=np.float64)

    def set_wheel_speeds(self, wheel_radps: NDArray[np.float64]) -> None:
        """Command the four wheel speeds (rad/s); the motors clip and rate-limit them."""
        w: list[float] = np.asarray(wheel_radps, dtype=np.float64).reshape(-1).tolist()
        if len(w) != 4 or not all(math.isfinite(v) for v in w):
            raise ValueError(
                f"set_wheel_speeds: expected 4 finite wheel speeds in rad/s "
                f"(1 FL, 2 FR, 3 RL, 4 RR), got {np.asarray(wheel_radps)!r}"
            )
        self._robot.body.command((w[0], w[1], w[2], w[3]))

    def read_dock(self) -> DockSensors:
        """Stopper switch, Expander travel and end-of-travel switch, pad load cells."""
        return self._robot.dock.sensors()

    def command_expander(self, command: ExpanderCommand) -> None:
        """``expand``, ``retract`` or ``hold`` the Expander (ValueError names bad ones)."""
        self._robot.dock.command_expander(command)

    def read_battery(self) -> BatteryReading:
        return self._robot.battery.reading()
