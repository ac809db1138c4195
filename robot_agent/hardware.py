"""The ``Hardware`` protocol: everything the agent may read from or command on a robot.

The simulator provides one implementation (``sim.hardware.SimHardware``); a real
robot would provide another (RealSense D435i + T265 + motor controller + the
docking actuator). The agent never sees ground truth: only these readings.
"""

from __future__ import annotations

import threading
from collections.abc import Callable
from dataclasses import dataclass
from typing import Literal, Protocol

import numpy as np
from numpy.typing import NDArray

from protocol.geometry import Pose2D

ExpanderCommand = Literal["expand", "retract", "hold"]


class CameraFrame:
    """One D435i RGB frame: ``image`` is H x W x 3 uint8 in BGR order (OpenCV's).

    A simulator may hand a frame out before its pixels exist (``deferred``): the image
    is made on first access, once, by whichever thread asks first (the perception
    worker, usually); a reader arriving meanwhile waits for it. Such a frame may also
    carry a ``recipe`` by which another process can make the same pixels itself
    (``FrameRecipe``): a vision process then renders the frame where it is processed,
    and no 0.9 MB frame crosses between processes.
    """

    __slots__ = ("_image", "_lock", "_make", "recipe", "seq", "stamp_s")

    def __init__(self, image: NDArray[np.uint8], stamp_s: float, seq: int) -> None:
        self._image: NDArray[np.uint8] | None = image
        self._make: Callable[[], NDArray[np.uint8]] | None = None
        self._lock: threading.Lock | None = None
        self.recipe: FrameRecipe | None = None
        self.stamp_s = stamp_s
        self.seq = seq

    @classmethod
    def deferred(
        cls,
        make_image: Callable[[], NDArray[np.uint8]],
        *,
        stamp_s: float,
        seq: int,
        recipe: FrameRecipe | None = None,
    ) -> CameraFrame:
        """A frame whose image ``make_image()`` renders when first read (or ``recipe``
        renders elsewhere: the same pixels)."""
        frame = cls(np.empty((0, 0, 3), np.uint8), stamp_s, seq)
        frame._image, frame._make, frame._lock = None, make_image, threading.Lock()
        frame.recipe = recipe
        return frame

    @property
    def rendered(self) -> bool:
        """The pixels exist in this process (reading ``image`` costs nothing more)."""
        return self._image is not None

    @property
    def image(self) -> NDArray[np.uint8]:
        image = self._image
        if image is not None:
            return image
        assert self._lock is not None and self._make is not None  # set by ``deferred``
        with self._lock:
            if self._image is None:
                self._image = self._make()
                self._make = None
            return self._image

    def __repr__(self) -> str:
        return f"CameraFrame(stamp_s={self.stamp_s!r}, seq={self.seq!r})"


class FrameMaker(Protocol):
    """What makes a camera's frames in another process: picklable, built there once."""

    def build(self) -> Callable[[object], NDArray[np.uint8]]:
        """The function from a ``FrameRecipe.capture`` to its frame."""
        ...


@dataclass(frozen=True, slots=True)
class FrameRecipe:
    """How another process makes a deferred frame's pixels: ``maker`` (the same for every
    frame of one camera, named by ``key``) applied to ``capture`` (a few floats)."""

    key: str
    maker: FrameMaker
    capture: object


@dataclass(frozen=True, slots=True)
class PoseReading:
    """The T265's pose of its own frame C2 in G (``G_T_C2``, paper Eq. 4), drifting."""

    g_T_c2: Pose2D
    stamp_s: float


@dataclass(frozen=True, slots=True)
class DockSensors:
    stopper_closed: bool
    expander_position_m: float  # pad travel from fully retracted, per side
    expander_end_of_travel: bool
    left_load_n: float
    right_load_n: float


@dataclass(frozen=True, slots=True)
class BatteryReading:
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

    def read_wheel_speeds(self) -> NDArray[np.float64]:
        """Measured wheel speeds (rad/s), order 1 FL, 2 FR, 3 RL, 4 RR."""
        ...

    def set_wheel_speeds(self, wheel_radps: NDArray[np.float64]) -> None:
        """Command the four wheel speeds (rad/s); the drive applies its own limits."""
        ...

    def read_dock(self) -> DockSensors: ...

    def command_expander(self, command: ExpanderCommand) -> None: ...

    def read_battery(self) -> BatteryReading: ...
