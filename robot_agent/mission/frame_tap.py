"""A ``Hardware`` pass-through that keeps the last camera frame it handed out.

The lane follower reads the camera through it; the fiducial localisation then
gets the very same frame (one render, one read per tick) via ``take_frame``.
"""

from __future__ import annotations

from protocol.geometry import FloatArray
from robot_agent.hardware import (
    BatteryReading,
    CameraFrame,
    DockSensors,
    ExpanderCommand,
    Hardware,
    PoseReading,
    RangeProfile,
    RangerReading,
)


class FrameTap:
    """A ``Hardware`` that passes everything through and keeps the last camera frame."""

    def __init__(self, hardware: Hardware) -> None:
        self.inner = hardware
        self.last_frame: CameraFrame | None = None
        self.frames_read = 0

    def take_frame(self) -> CameraFrame | None:
        frame, self.last_frame = self.last_frame, None
        return frame

    def read_camera(self) -> CameraFrame | None:
        frame = self.inner.read_camera()
        if frame is not None:
            self.last_frame = frame
            self.frames_read += 1
        return frame

    def now_s(self) -> float:
        return self.inner.now_s()

    def read_pose(self) -> PoseReading:
        return self.inner.read_pose()

    def read_range_profile(self) -> RangeProfile:
        return self.inner.read_range_profile()

    def read_rangers(self) -> RangerReading:
        return self.inner.read_rangers()

    def read_wheel_speeds(self) -> FloatArray:
        return self.inner.read_wheel_speeds()

    def set_wheel_speeds(self, wheel_radps: FloatArray) -> None:
        self.inner.set_wheel_speeds(wheel_radps)

    def read_dock(self) -> DockSensors:
        return self.inner.read_dock()

    def command_expander(self, command: ExpanderCommand) -> None:
        self.inner.command_expander(command)

    def read_battery(self) -> BatteryReading:
        return self.inner.read_battery()
