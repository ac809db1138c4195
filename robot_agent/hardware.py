"""The ``Hardware`` protocol: everything the agent may read from or command on a robot.

A robot offers a clock, the RealSense D435i's RGB stream (camera C1) and its depth
stream (as a front range profile), the T265's drifting pose (C2), the motor
controller's four wheels, the docking mechanism (the stopper switch, the Expander's
linear actuator and the pads' load cells) and the battery gauge. The simulator provides one implementation (``sim.hardware.SimHardware``);
a real robot provides another over its drivers (librealsense for both cameras, the
motor and actuator controllers). The agent never sees ground truth: only these
readings.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
from numpy.typing import NDArray

from protocol.geometry import Pose2D

ExpanderCommand = Literal["expand", "retract", "hold"]


class CameraFrame(Protocol):
    """One D435i RGB frame as the camera driver hands it out."""

    @property
    def image(self) -> NDArray[np.uint8]:
        """H x W x 3 uint8 in BGR order (OpenCV's); a driver may map or copy the pixels
        out of its own buffers on first access, so read it only where it is needed."""
        ...

    @property
    def stamp_s(self) -> float:
        """The shutter time on the robot's clock (``Hardware.now_s``)."""
        ...

    @property
    def seq(self) -> int:
        """The frame's number in the stream; a gap is a frame the reader skipped."""
        ...


@dataclass(frozen=True, slots=True)
class PixelFrame:
    """A ``CameraFrame`` whose pixels are already in memory."""

    image: NDArray[np.uint8]
    stamp_s: float
    seq: int


@dataclass(frozen=True, slots=True)
class PoseReading:
    """The T265's pose of its own frame C2 in G (``G_T_C2``, paper Eq. 4), drifting."""

    g_T_c2: Pose2D
    stamp_s: float


@dataclass(frozen=True, slots=True)
class RangeProfile:
    """The D435i's newest depth frame as a front range profile (``protocol.robot.DepthSpec``).

    In the profile's planar frame D (under the depth camera's optical centre, x along
    the ground projection of its optical axis, y left): for each bearing bin, the
    horizontal range to the nearest point of the frame whose height above the floor
    lies in the spec's band, which is what a driver computes from the depth image and
    the mount calibration (the floor and whatever is higher than the band dropped).

    ``ranges_m[i]`` is ``inf`` when the bin's valid pixels saw nothing in the band up
    to ``max_range_m``, and ``nan`` when it had no valid depth at all: closer than
    ``min_range_m``, a hole (dark or shiny surfaces, the stereo pair's invalid band at
    the image's left edge) or a dropped frame region. Ranges carry the stereo noise
    (growing with range squared), mixed "flying" pixels at silhouettes and the robot's
    own calibration error; nothing is filtered over time.
    """

    bearings_rad: NDArray[np.float64]  # (N,) bin centres, right to left
    ranges_m: NDArray[np.float64]  # (N,) horizontal range, inf clear, nan no data
    stamp_s: float  # the frame's time on the robot's clock
    seq: int  # the frame's number in the depth stream


@dataclass(frozen=True, slots=True)
class RangerReading:
    """The flank rangers' newest readings (``protocol.robot.RobotSpec.rangers``, in that
    order): the range to the nearest echo in each beam, ``inf`` for none, with the
    sensor's noise; a body closer than its minimum range reads the minimum range."""

    ranges_m: tuple[float, ...]
    stamp_s: float  # the readings' time on the robot's clock
    seq: int


@dataclass(frozen=True, slots=True)
class DockSensors:
    """The docking mechanism's switches, the Expander's travel and the pads' load cells."""

    stopper_closed: bool
    expander_position_m: float  # pad travel from fully retracted, per side
    expander_end_of_travel: bool
    left_load_n: float
    right_load_n: float


@dataclass(frozen=True, slots=True)
class BatteryReading:
    """The battery gauge."""

    state_of_charge: float  # 0..1
    charging: bool


class Hardware(Protocol):
    """A robot's sensors and actuators, as the agent sees them."""

    def now_s(self) -> float:
        """Monotonic time of the robot's clock (simulated time in simulation)."""
        ...

    def read_camera(self) -> CameraFrame | None:
        """The newest camera frame not yet returned, or None if there is none."""
        ...

    def read_pose(self) -> PoseReading:
        """The newest pose-sensor reading."""
        ...

    def read_range_profile(self) -> RangeProfile:
        """The newest depth frame as a front range profile (read while docking only:
        on a robot the driver reduces a depth frame on request)."""
        ...

    def read_rangers(self) -> RangerReading:
        """The flank rangers' newest readings (10 Hz)."""
        ...

    def read_wheel_speeds(self) -> NDArray[np.float64]:
        """Measured wheel speeds (rad/s), order 1 FL, 2 FR, 3 RL, 4 RR."""
        ...

    def set_wheel_speeds(self, wheel_radps: NDArray[np.float64]) -> None:
        """Command the four wheel speeds (rad/s); the drive applies its own limits."""
        ...

    def read_dock(self) -> DockSensors:
        """The newest docking-mechanism reading."""
        ...

    def command_expander(self, command: ExpanderCommand) -> None:
        """``expand`` the Expander's pads apart, ``retract`` them, or ``hold`` them still."""
        ...

    def read_battery(self) -> BatteryReading:
        """The newest battery-gauge reading."""
        ...
