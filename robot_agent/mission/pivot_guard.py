"""The protective field of a towed pivot, from the flank rangers.

A pivot (``transfers.Pivot``) swings the robot sideways round the chair's main axle,
where the forward depth camera does not look: the robot's flank leads, at ``l_v``
times the turn rate. The ranger on that flank (the left one turning
counter-clockwise, ``protocol.robot.RobotSpec.rangers``) measures what stands in the
way, and the robot's ``ProtectiveField`` rules on it as on a depth frame while
driving, along the arc the flank travels: the pivot slows to a stop short of the
obstacle (the field's stand-off), holds, tells the dispatcher ``blocked`` after the
field's limit, and turns on once the flank has been clear for the settle time. Too
close for a comfort stop is an emergency stop, reported as such; the pivot's rate
then ramps to zero at its own acceleration limit (a slow turn: 0.17 m/s at the
flank of a standard chair's robot).
"""

from __future__ import annotations

import math

from robot_agent.mission.context import MissionContext

FLANK_BLIND_M = 0.02  # [m] a ranger reading at its minimum range: something at the flank


class PivotGuard:
    """One pivot's hold: ``free_rad`` each tick (None: no field, or nothing in the way)."""

    def __init__(self, ctx: MissionContext, radius_m: float) -> None:
        self._ctx = ctx
        self.radius_m = max(radius_m, 0.1)  # [m] the robot's centre from the axle
        self.turned_rad = 0.0
        if ctx.guard is not None:
            ctx.guard.reset(ctx.hardware.now_s())

    def free_rad(
        self, omega_radps: float, sign: float, left_rad: float, dt_s: float
    ) -> float | None:
        """How much farther the pivot may turn now (rad), turning the way ``sign`` says."""
        guard = self._ctx.guard
        if guard is None or sign == 0.0:
            return None
        hw = self._ctx.hardware
        now = hw.now_s()
        self.turned_rad += abs(omega_radps) * dt_s
        clearance = None
        if guard.due(now):
            clearance = self._flank_clearance_m(sign)
        r = self.radius_m
        command = guard.update(
            now,
            clearance,
            speed_mps=abs(omega_radps) * r,
            travelled_m=self.turned_rad * r,
            planned_m=max(left_rad, 0.0) * r,
        )
        if command.emergency and abs(omega_radps) < 1e-3:
            guard.stopped(now)  # at rest after the hard stop: hold from now
        return None if command.free_m is None else command.free_m / r

    def _flank_clearance_m(self, sign: float) -> float:
        """The leading flank ranger's range (inf: nothing in its beam)."""
        specs = self._ctx.robot.rangers
        reading = self._ctx.hardware.read_rangers()
        leading = [
            (spec, rng) for spec, rng in zip(specs, reading.ranges_m, strict=False)
            if math.sin(spec.yaw_rad) * sign > 0.5
        ]  # fmt: skip
        if not leading:
            return math.inf
        spec, nearest = min(leading, key=lambda pair: pair[1])
        if nearest <= spec.min_range_m:
            nearest = FLANK_BLIND_M
        guard = self._ctx.guard
        if guard is not None and math.isfinite(nearest):
            guard.saw("obstacle", (spec.mount_x_m, spec.mount_y_m + math.copysign(nearest, sign)))
        return nearest
