"""Measuring the waiting chair before backing onto it (the docking's LOOK and MEASURE).

The camera is at the robot's front and the ramp at its back, so the robot first
stands ``dock_look_m`` ahead of the station's docking pose FACING the chair (a run
along the lane arrives that way already), holds still, and reads
``dock_look_frames`` depth frames. Their per-bin median goes to the caster fit
(``caster_fit``), and the fit, placed in G with the mean pose estimate over the
frames, gives the docking pose along the chair's own line:

    G_T_dock = G_T_R * R_T_W * (l_v, 0, 0)

The chair's offset from where it should stand is its caster midpoint in the frame
of the nominal one (the station's docking pose moved by ``caster_offset - l_v``):
x forward (the chair's front), y to the patient's left, and W's yaw. A chair
within ``dock_reach_lateral_m``, ``dock_reach_along_m`` and ``dock_reach_yaw_rad``
of it is docked; a chair farther off is shown to staff with that offset.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

from protocol.geometry import FloatArray, Pose2D, wrap_angle
from protocol.robot import DEFAULT_WHEELCHAIR, WHEELCHAIR_CATALOG, RobotSpec, WheelchairModel
from robot_agent.hardware import Hardware
from robot_agent.mission.caster_fit import CasterFit, NoFit, fit_caster_pair, merge_profiles
from robot_agent.mission.settings import MissionSettings

SEARCH_MARGIN_M = 0.15  # [m] casters are looked for this far beyond the reach, to report them


@dataclass(frozen=True, slots=True)
class ChairSighting:
    """One measurement of the waiting chair (module docstring)."""

    t_s: float  # when the last frame was read
    robot_pose: Pose2D  # the robot's estimate in G over the frames
    fit: CasterFit  # the casters in R
    offset: Pose2D  # the caster midpoint from where it should stand (nominal frame)
    dock_target: Pose2D  # G: where the robot stands docked to this chair

    def within(self, settings: MissionSettings) -> bool:
        """The chair stands where the robot docks it (``dock_reach_*``)."""
        o = self.offset
        return (
            abs(o.y_m) <= settings.dock_reach_lateral_m
            and abs(o.x_m) <= settings.dock_reach_along_m
            and abs(o.yaw_rad) <= settings.dock_reach_yaw_rad
        )

    def describe(self) -> str:
        """The offset as staff at the chair would act on it."""
        o = self.offset
        side = "left" if o.y_m >= 0 else "right"
        along = "ahead of" if o.x_m >= 0 else "behind"
        turn = "left" if o.yaw_rad >= 0 else "right"
        return (
            f"its casters stand {abs(o.y_m) * 100:.1f} cm to the patient's {side} and "
            f"{abs(o.x_m) * 100:.1f} cm {along} the floor marks, the chair turned "
            f"{abs(math.degrees(o.yaw_rad)):.1f} deg to its {turn}"
        )


def nominal_casters(station_pose: Pose2D, model: WheelchairModel) -> Pose2D:
    """Where a chair's caster midpoint stands at the station, facing the towing direction."""
    return station_pose.compose(Pose2D(model.caster_offset_m - model.l_v_m, 0.0, 0.0))


def look_pose(dock_target: Pose2D, look_m: float) -> Pose2D:
    """``look_m`` ahead of a docking pose, turned round to face the chair."""
    return dock_target.compose(Pose2D(look_m, 0.0, math.pi))


def mean_pose(poses: Sequence[Pose2D]) -> Pose2D:
    """The mean of nearby poses (yaw averaged through its wrapped differences)."""
    first = poses[0]
    n = len(poses)
    return Pose2D(
        sum(p.x_m for p in poses) / n,
        sum(p.y_m for p in poses) / n,
        wrap_angle(first.yaw_rad + sum(wrap_angle(p.yaw_rad - first.yaw_rad) for p in poses) / n),
    )


class ChairLook:
    """Collects depth frames while the robot stands still, then fits the chair."""

    def __init__(
        self,
        hardware: Hardware,
        robot: RobotSpec,
        settings: MissionSettings,
        station_pose: Pose2D,
        model: WheelchairModel | None,
    ) -> None:
        """``model``: the order's chair; None: any catalog model."""
        self._hw = hardware
        self._robot = robot
        self._s = settings
        self.station_pose = station_pose
        self._models = [model] if model is not None else list(WHEELCHAIR_CATALOG.values())
        self._nominal = model or WHEELCHAIR_CATALOG[DEFAULT_WHEELCHAIR]
        self._ranges: list[FloatArray] = []
        self._poses: list[Pose2D] = []
        self._last_seq: int | None = None

    def reset(self) -> None:
        self._ranges, self._poses, self._last_seq = [], [], None

    def step(self, pose: Pose2D) -> ChairSighting | NoFit | None:
        """Read the newest frame if it is new; the sighting once enough are in."""
        profile = self._hw.read_range_profile()
        if profile.seq == self._last_seq:
            return None
        self._last_seq = profile.seq
        self._ranges.append(profile.ranges_m)
        self._poses.append(pose)
        if len(self._ranges) < self._s.dock_look_frames:
            return None
        s = self._s
        robot_pose = mean_pose(self._poses)
        expected = robot_pose.inverse().compose(nominal_casters(self.station_pose, self._nominal))
        fit = fit_caster_pair(
            profile.bearings_rad,
            merge_profiles(self._ranges),
            r_T_d=self._robot.depth.robot_T_depth(),
            models=self._models,
            expected_mid_r=(expected.x_m, expected.y_m),
            search_radius_m=max(s.dock_reach_lateral_m, s.dock_reach_along_m) + SEARCH_MARGIN_M,
        )
        self.reset()
        if isinstance(fit, NoFit):
            return fit
        return self._sighting(profile.stamp_s, robot_pose, fit)

    def _sighting(self, t_s: float, robot_pose: Pose2D, fit: CasterFit) -> ChairSighting:
        casters_g = robot_pose.compose(Pose2D(fit.mid_x_m, fit.mid_y_m, fit.yaw_rad))
        offset = nominal_casters(self.station_pose, fit.model).inverse().compose(casters_g)
        target = robot_pose.compose(fit.docking_pose())
        return ChairSighting(t_s, robot_pose, fit, offset, target)
