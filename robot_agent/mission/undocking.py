"""Undocking: retract the Expander first, then drive straight ahead off the casters.

Driving away with the pads out would drag the casters off the deck (the
simulator reports it as a dock fault), so the move starts only once the pads
are back and neither load cell reads a contact. The chair stays where it was
towed; the robot ends ``undock_clear_m`` ahead of where it stood.
"""

from __future__ import annotations

import dataclasses
import enum

from protocol.geometry import Pose2D
from robot_agent.control.point_to_pose import PointToPoseController, PoseLimits
from robot_agent.mission.context import MotionContext
from robot_agent.mission.docking import RETRACTED_M
from robot_agent.mission.outcomes import Failed, Undocked

CLEAR_TOLERANCE_M = 0.02  # [m] the drive-away move only needs to get clear


class UndockPhase(enum.Enum):
    RETRACT = "retract"
    DRIVE_AWAY = "drive_away"
    DONE = "done"
    FAILED = "failed"


class UndockingSequence:
    """Tick-driven undocking; ``step`` once per control period."""

    def __init__(self, ctx: MotionContext) -> None:
        """Starts retracting the Expander at once."""
        self._hw = ctx.hardware
        self._drive = ctx.drive
        self._s = ctx.settings
        limits = dataclasses.replace(
            PoseLimits.from_settings(ctx.agent),
            position_tolerance_m=CLEAR_TOLERANCE_M,
            yaw_tolerance_rad=ctx.settings.dock_align_yaw_tolerance_rad * 5.0,
            speed_max_mps=min(ctx.agent.pose_speed_max_mps, 0.25),
        )
        self._mover = PointToPoseController(limits)
        self.phase = UndockPhase.RETRACT
        self.reason = ""
        self._goal: Pose2D | None = None
        self._timer_s = 0.0
        self._hw.command_expander("retract")

    @property
    def done(self) -> bool:
        return self.phase in (UndockPhase.DONE, UndockPhase.FAILED)

    def step(self, pose: Pose2D, dt_s: float) -> Undocked | Failed | None:
        """One control step from the robot's estimated pose in G; the outcome once done."""
        self._timer_s += dt_s
        if self.phase is UndockPhase.RETRACT:
            self._retract(pose)
        elif self.phase is UndockPhase.DRIVE_AWAY:
            assert self._goal is not None
            out = self._mover.step(pose, self._goal, dt_s)
            if out.reached:
                self._drive.stop()
                self.phase = UndockPhase.DONE
                self.reason = "pads retracted, drove clear of the wheelchair"
            else:
                self._drive.twist(out.twist)
        if self.phase is UndockPhase.DONE:
            return Undocked()
        if self.phase is UndockPhase.FAILED:
            return Failed("order_failed", self.reason)
        return None

    def _retract(self, pose: Pose2D) -> None:
        self._drive.stop()
        dock = self._hw.read_dock()
        touching = max(dock.left_load_n, dock.right_load_n) > self._s.dock_contact_load_n
        if dock.expander_position_m <= RETRACTED_M and not touching:
            self._hw.command_expander("hold")
            self._goal = pose.compose(Pose2D(self._s.undock_clear_m, 0.0, 0.0))
            self.phase = UndockPhase.DRIVE_AWAY
            self._mover.reset()
        elif self._timer_s > self._s.retract_timeout_s:
            self.phase = UndockPhase.FAILED
            self.reason = (
                f"the Expander did not retract within {self._s.retract_timeout_s:.0f} s "
                f"({dock.expander_position_m:.3f} m out, loads {dock.left_load_n:.0f} / "
                f"{dock.right_load_n:.0f} N): not driving away with the pads out"
            )
