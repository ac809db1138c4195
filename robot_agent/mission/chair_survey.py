"""The docking's first steps: face the chair, measure it, hold for staff if it is out of reach.

LOOK is a point-to-pose move to the look pose (``chair_look.look_pose``): loose
tolerances, since the fit is relative to wherever the robot stands. MEASURE
stands still for ``dock_settle_s`` and then hands depth frames to ``ChairLook``
until it has its sighting. A chair out of reach, or none found, puts the survey
in BLOCKED: the wheels stay stopped and the notice goes out once (``NeedsStaff``,
which the executor turns into a ``dock_blocked`` event and a state warning) until
``start`` measures again (staff sent ``retry_docking``) or ``dock_help_timeout_s``
passes and the survey fails with the reason.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass

from protocol.geometry import Pose2D
from protocol.robot import WheelchairModel
from robot_agent.control.point_to_pose import PointToPoseController, PoseLimits
from robot_agent.mission.caster_fit import NoFit
from robot_agent.mission.chair_look import ChairLook, ChairSighting, look_pose
from robot_agent.mission.context import MotionContext
from robot_agent.mission.dock_types import DockPhase
from robot_agent.mission.outcomes import NeedsStaff
from robot_agent.settings import AgentSettings

LOOK_TOLERANCE_M = 0.02  # [m] the look pose needs no docking precision: the fit is relative
LOOK_YAW_TOLERANCE_RAD = math.radians(2.0)


@dataclass(frozen=True, slots=True)
class SurveyFailed:
    """The survey cannot go on (no way to the look pose, nobody moved the chair)."""

    reason: str


def look_pose_limits(agent: AgentSettings) -> PoseLimits:
    """Point-to-pose limits for the move to the look pose: loose tolerances."""
    return dataclasses.replace(
        PoseLimits.from_settings(agent),
        position_tolerance_m=LOOK_TOLERANCE_M,
        yaw_tolerance_rad=LOOK_YAW_TOLERANCE_RAD,
    )


class ChairSurvey:
    """LOOK, MEASURE and BLOCKED of one docking; ``step`` once per control period."""

    def __init__(
        self, ctx: MotionContext, station_pose: Pose2D, model: WheelchairModel | None
    ) -> None:
        """``model``: the order's chair; None: any catalog model."""
        self._drive = ctx.drive
        self._s = ctx.settings
        self._mover = PointToPoseController(look_pose_limits(ctx.agent))
        self._look = ChairLook(ctx.hardware, ctx.robot, ctx.settings, station_pose, model)
        self.station_pose = station_pose
        self.phase = DockPhase.LOOK
        self.look_at = look_pose(station_pose, ctx.settings.dock_look_m)
        self.blocked: NeedsStaff | None = None  # why the robot waits for staff, while it does
        self.sightings: list[ChairSighting] = []  # every measurement, in reach or not
        self._timer_s = 0.0

    def start(self, look_at: Pose2D) -> None:
        """Measure (again) from ``look_at``."""
        self.look_at = look_at
        self.blocked = None
        self._go(DockPhase.LOOK)

    def resume(self) -> None:
        """After a pause: the move restarts from rest, a measurement from standstill."""
        self._mover.reset()
        if self.phase is DockPhase.MEASURE:
            self._go(DockPhase.MEASURE)

    def step(self, pose: Pose2D, dt_s: float) -> ChairSighting | NeedsStaff | SurveyFailed | None:
        """The sighting of a chair in reach, the notice on the step the robot starts
        waiting, a failure, or None while it goes on."""
        self._timer_s += dt_s
        if self.phase is DockPhase.LOOK:
            return self._move(pose, dt_s)
        if self.phase is DockPhase.MEASURE:
            return self._measure(pose)
        self._drive.stop()
        if self.blocked is not None and self._timer_s > self._s.dock_help_timeout_s:
            timeout = self._s.dock_help_timeout_s
            return SurveyFailed(f"{self.blocked.reason}; no retry within {timeout:.0f} s")
        return None

    def _go(self, phase: DockPhase) -> None:
        self.phase = phase
        self._timer_s = 0.0
        self._mover.reset()
        self._look.reset()

    def _move(self, pose: Pose2D, dt_s: float) -> SurveyFailed | None:
        out = self._mover.step(pose, self.look_at, dt_s)
        if out.reached:
            self._drive.stop()
            self._go(DockPhase.MEASURE)
        elif self._timer_s > self._s.dock_move_timeout_s:
            self._drive.stop()
            return SurveyFailed(
                f"could not turn to face the chair within {self._s.dock_move_timeout_s:.0f} s "
                f"({out.distance_m * 100:.1f} cm from the pose to measure it from)"
            )
        else:
            self._drive.twist(out.twist)
        return None

    def _measure(self, pose: Pose2D) -> ChairSighting | NeedsStaff | None:
        """Stand still (``dock_settle_s``), then fit the chair to the depth frames."""
        self._drive.stop()
        if self._timer_s < self._s.dock_settle_s:
            return None
        seen = self._look.step(pose)
        if seen is None:
            return None
        if isinstance(seen, NoFit):
            return self._block(
                "chair_not_found",
                f"no wheelchair found at the pickup: {seen.reason}; put the chair on the floor "
                "marks facing the robot, then retry docking",
            )
        self.sightings.append(seen)
        s = self._s
        if not seen.within(s):
            return self._block(
                "chair_out_of_reach",
                f"chair out of reach: {seen.describe()} (the robot docks a chair within "
                f"{s.dock_reach_lateral_m * 100:.0f} cm to either side, "
                f"{s.dock_reach_along_m * 100:.0f} cm ahead or behind and "
                f"{math.degrees(s.dock_reach_yaw_rad):.0f} deg of the floor marks); move it "
                "onto the marks, then retry docking",
            )
        return seen

    def _block(self, code: str, reason: str) -> NeedsStaff:
        self.blocked = NeedsStaff(code, reason)
        self._go(DockPhase.BLOCKED)
        return self.blocked
