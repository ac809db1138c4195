"""The protective field's hold on one run of edges (``edge_run.RunDriver``).

Each tick of a driving run the guard reads a depth frame when one is due, asks the
robot's ``ProtectiveField`` (control/protective_field.py) for its ruling, and either
hands the lane follower a stop short of the obstacle (``limit``: the nearer of the
run's own stop and the field's) or, to avoid a collision, brakes the wheels hard
itself (``rule`` returns the speed then) until the robot stands, when the follower
plans on from standstill.
"""

from __future__ import annotations

from protocol.robot import WheelchairModel
from robot_agent.control.protective_field import FieldCommand, ranger_points_r
from robot_agent.lane_follower import LaneFollower, StopAfterDistance
from robot_agent.mission.context import MissionContext
from robot_agent.mission.instant_actions import Brake

TYRE_M = 0.04  # [m] the chair's main wheels reach this far beyond their track


class RunGuard:
    def __init__(self, ctx: MissionContext, chair: WheelchairModel | None) -> None:
        self._ctx = ctx
        self._chair = chair
        self.command = FieldCommand("clear", None, False)  # the field's last ruling
        self.binds = False  # the field's stop, not the run's, is the one ahead
        self._hard_brake: Brake | None = None
        self._driving_k = 0.0  # [1/m] the corridor's curvature when the robot last moved
        if ctx.guard is not None:
            ctx.guard.reset(ctx.hardware.now_s())

    def half_width_m(self) -> float:
        """Half the swept width: the robot body, or towing the chair's wheels if wider."""
        half = self._ctx.robot.drive.body_width_m / 2.0
        if self._chair is not None:
            half = max(half, self._chair.main_wheel_track_m / 2.0 + TYRE_M)
        return half

    def rule(
        self,
        dt_s: float,
        follower: LaneFollower,
        *,
        speed_mps: float,
        braking_mps2: float,
        travelled_m: float,
        to_stop_m: float,
        curvature_per_m: float,
    ) -> float | None:
        """This tick's ruling; the speed commanded if the guard braked the wheels hard."""
        guard = self._ctx.guard
        if guard is None:
            return None
        hw = self._ctx.hardware
        now = hw.now_s()
        # held by the field, the robot stands where it stopped and will drive on along
        # the arc it stopped on: judge that corridor, not the straight one a halted
        # follower reports (which let a robot stopped mid-corner for someone beside the
        # turn drive on into them)
        if speed_mps > 0.05 or guard.mode not in ("held", "emergency"):
            self._driving_k = curvature_per_m
        clearance = None
        if guard.due(now):
            clearance = guard.measure(
                hw.read_range_profile(),
                curvature_per_m=self._driving_k,
                half_width_m=self.half_width_m(),
                front_m=self._ctx.robot.drive.body_length_m / 2.0,
                beside_r=ranger_points_r(self._ctx.robot.rangers, hw.read_rangers()),
            )
        self.command = guard.update(
            now,
            clearance,
            speed_mps=speed_mps,
            travelled_m=travelled_m,
            planned_m=to_stop_m,
            braking_mps2=braking_mps2,
        )
        if not self.command.emergency:
            return None
        if self._hard_brake is None:
            s = guard.s
            self._hard_brake = Brake(
                hw,
                self._ctx.robot.drive,
                decel_mps2=s.emergency_decel_mps2,
                jerk_mps3=s.emergency_jerk_mps3,
            )
            self._hard_brake.start()
        if self._hard_brake.step(dt_s):
            self._hard_brake = None
            follower.halt()
            guard.stopped(now)
            return 0.0
        return speed_mps

    def limit(
        self, stop: StopAfterDistance | None, *, remaining_m: float, travelled_m: float
    ) -> StopAfterDistance | None:
        """The run's stop, or the field's if that comes first (short of the obstacle)."""
        free = self.command.free_m
        self.binds = free is not None and (stop is None or free < max(0.0, remaining_m))
        if free is not None and self.binds:
            return StopAfterDistance(travelled_m + free)
        return stop
