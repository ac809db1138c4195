"""Robot and wheelchair descriptions shared by the agent, the simulator and the dispatcher.

The agent uses these as its calibration; the simulator uses them as the nominal
truth (it may perturb them to be honest about calibration error).
"""

from __future__ import annotations

import math

import numpy as np
from pydantic import BaseModel, ConfigDict, Field

from protocol.geometry import FloatArray, Pose2D

# What the agent is shown to drive, in the map's terms. ``towfleet map check``
# (routing.map_check) holds a map to these; docs/map-check.md gives the reasons.
# [m] tightest taped arc the agent is proven to follow: maps/tape_courses.yaml's arc-40cm,
# towing and standalone (bench tracking; the arcs' curvature comes from the map prior)
TOW_PROVEN_ARC_RADIUS_M = 0.40
TOW_ARC_RADIUS_GOAL_M = 0.40  # [m] issue 13's goal for the agent; a tighter arc is an error
DOCK_STRAIGHT_APPROACH_M = 1.5  # [m] straight tape a station needs on its docking side
DOCK_STRAIGHT_TOLERANCE_M = 0.01  # [m] tape within this of the docking line counts as straight
LANE_HUE_MARGIN_DEG = 16.0  # [deg] half width of the hue range the agent takes as a tape's colour


class _Frozen(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class MecanumSpec(_Frozen):
    """Four mecanum wheels in X configuration (DESIGN.md, "Frames and symbols")."""

    wheel_radius_m: float = Field(0.05, gt=0, description="R_w, the wheel RADIUS")
    half_wheelbase_m: float = Field(0.20, gt=0, description="l_x, centre to axle along x")
    half_track_m: float = Field(0.18, gt=0, description="l_y, centre to wheel along y")
    max_wheel_speed_radps: float = Field(30.0, gt=0)
    max_wheel_accel_radps2: float = Field(60.0, gt=0)
    body_length_m: float = 0.56
    body_width_m: float = 0.46


class CameraSpec(_Frozen):
    """The D435i RGB camera C1: pinhole intrinsics and mount on the robot.

    The mount is given in the robot frame R: optical centre at (x, y, z), the
    optical axis yawed by ``yaw_rad`` and pitched ``pitch_down_rad`` below horizontal.
    """

    width_px: int = 640
    height_px: int = 480
    hfov_rad: float = math.radians(69.0)
    vfov_rad: float = math.radians(42.0)
    mount_x_m: float = 0.26
    mount_y_m: float = 0.0
    mount_z_m: float = 0.40
    mount_yaw_rad: float = 0.0
    pitch_down_rad: float = math.radians(40.0)

    @property
    def fx_px(self) -> float:
        return (self.width_px / 2.0) / math.tan(self.hfov_rad / 2.0)

    @property
    def fy_px(self) -> float:
        return (self.height_px / 2.0) / math.tan(self.vfov_rad / 2.0)

    @property
    def cx_px(self) -> float:
        return (self.width_px - 1) / 2.0

    @property
    def cy_px(self) -> float:
        return (self.height_px - 1) / 2.0

    def robot_T_c1(self) -> Pose2D:
        """The planar camera frame C1 in R: origin under the optical centre, x along
        the ground projection of the optical axis, y left."""
        return Pose2D(self.mount_x_m, self.mount_y_m, self.mount_yaw_rad)


class PoseSensorSpec(_Frozen):
    """The T265 tracking camera C2: mount in R and its error model."""

    mount_x_m: float = 0.22
    mount_y_m: float = 0.0
    mount_yaw_rad: float = 0.0
    rate_hz: float = Field(200.0, gt=0)
    position_noise_m: float = 0.002
    yaw_noise_rad: float = 0.002
    drift_per_m: float = Field(0.01, ge=0, description="random-walk position bias per metre driven")
    yaw_drift_rad_per_m: float = Field(0.002, ge=0)

    def robot_T_c2(self) -> Pose2D:
        return Pose2D(self.mount_x_m, self.mount_y_m, self.mount_yaw_rad)


class DepthSpec(_Frozen):
    """The D435i depth stream, read as a front range profile (``Hardware.read_range_profile``).

    The stereo pair shares the RGB camera's housing and mount: the optical centre at
    (x, y, z) in R, pitched ``pitch_down_rad`` below horizontal, so the profile's
    planar frame D sits where C1's does. A driver turns each 848 x 480 depth frame into
    the nearest return per bearing among the points between ``band_min_height_m`` and
    ``band_max_height_m`` above the floor (the floor and everything above the band
    dropped, as depthimage_to_laserscan does). The noise fields are the datasheet's
    error model, which the simulator applies and the agent may use to weigh readings:
    the depth RMS error of a stereo pair is ``z^2 * subpixel / (f * B)`` (Intel's
    "Tuning depth cameras for best performance"), below 2 % at 2 m as specified.
    """

    hfov_rad: float = Field(math.radians(87.0), gt=0, description="depth field of view")
    vfov_rad: float = Field(math.radians(58.0), gt=0)
    width_px: int = Field(848, gt=0, description="depth image width (sets f for the noise)")
    mount_x_m: float = 0.26
    mount_y_m: float = 0.0
    mount_z_m: float = 0.40
    pitch_down_rad: float = math.radians(40.0)
    rate_hz: float = Field(30.0, gt=0, description="depth frames per second")
    min_range_m: float = Field(0.2, gt=0, description="closer than this: no valid depth")
    max_range_m: float = Field(3.0, gt=0, description="farther than this: reported clear")
    bearing_step_rad: float = Field(math.radians(0.25), gt=0, description="profile bin width")
    band_min_height_m: float = Field(0.03, ge=0, description="lowest point kept above the floor")
    band_max_height_m: float = Field(0.35, gt=0, description="highest point kept")
    baseline_m: float = Field(0.05, gt=0, description="stereo baseline B")
    subpixel_rms: float = Field(0.1, gt=0, description="disparity error RMS, pixels")
    noise_floor_m: float = Field(0.001, ge=0, description="range noise added at any distance")
    dropout_prob: float = Field(0.05, ge=0, le=1, description="bins without valid depth")
    flying_pixel_prob: float = Field(
        0.3,
        ge=0,
        le=1,
        description="silhouette bins returning a range between fore- and background",
    )
    outlier_prob: float = Field(0.002, ge=0, le=1, description="bins with a random range")
    bearing_calibration_sigma_rad: float = Field(
        math.radians(0.2), ge=0, description="mount yaw error of a robot's depth camera"
    )
    scale_calibration_sigma: float = Field(0.003, ge=0, description="depth scale error")

    @property
    def focal_px(self) -> float:
        return (self.width_px / 2.0) / math.tan(self.hfov_rad / 2.0)

    def range_sigma_m(self, range_m: float) -> float:
        """Depth RMS error at ``range_m``: noise floor + z^2 subpixel / (f B)."""
        return self.noise_floor_m + range_m**2 * self.subpixel_rms / (
            self.focal_px * self.baseline_m
        )

    def bearings_rad(self) -> FloatArray:
        """Bin centres from right (-hfov/2) to left (+hfov/2), counter-clockwise in D."""
        n = max(1, round(self.hfov_rad / self.bearing_step_rad))
        return (np.arange(n) + 0.5) * (self.hfov_rad / n) - self.hfov_rad / 2.0

    def robot_T_depth(self) -> Pose2D:
        """The profile's planar frame D in R: under the optical centre, x along the
        ground projection of the optical axis."""
        return Pose2D(self.mount_x_m, self.mount_y_m, 0.0)


class DockSpec(_Frozen):
    """The docking mechanism: ramp, stopper and Expander (paper Sec. 2.2.2).

    Where the casters rest against the stopper is a property of the chair (its
    caster forks), so each catalog model's ``l_v_m`` carries it: the caster axles
    rest at ``caster_offset_m - l_v_m`` along R x.
    """

    ramp_capture_lateral_m: float = Field(0.05, gt=0, description="max caster-centre offset")
    ramp_capture_yaw_rad: float = Field(math.radians(8.0), gt=0)
    expander_min_span_m: float = Field(0.26, gt=0, description="pad-to-pad width retracted")
    expander_max_span_m: float = Field(0.56, gt=0, description="pad-to-pad width at end of travel")
    expander_speed_mps: float = Field(0.05, gt=0, description="each pad's linear speed")
    pad_stiffness_n_per_m: float = Field(20000.0, gt=0)
    load_threshold_n: float = Field(120.0, gt=0, description="mean pad load that ends expansion")
    load_cell_noise_n: float = Field(3.0, ge=0)
    asymmetry_limit_n: float = Field(60.0, gt=0, description="max left/right load difference")


class RangerSpec(_Frozen):
    """An ultrasonic ranger on a flank of the robot (``Hardware.read_rangers``): a
    MaxBotix LV-EZ0-class sensor, the widest beam of its family. It reports the nearest
    echo within ``beam_half_angle_rad`` of its axis; the towed pivot, which swings the
    robot sideways where the forward depth camera cannot look, stops for it."""

    mount_x_m: float = 0.0  # in R
    mount_y_m: float = Field(0.23, description="+: the left flank (the body is 0.46 m wide)")
    yaw_rad: float = Field(math.pi / 2.0, description="its axis in R (+pi/2: looking left)")
    beam_half_angle_rad: float = Field(math.radians(30.0), gt=0)
    min_range_m: float = Field(0.15, gt=0, description="closer reads this (the near field)")
    max_range_m: float = Field(2.5, gt=0, description="farther: no echo (inf)")
    rate_hz: float = Field(10.0, gt=0)
    sigma_m: float = Field(0.01, ge=0, description="range noise at any distance")
    sigma_per_m: float = Field(0.01, ge=0, description="range noise per metre of range")
    dropout_prob: float = Field(0.02, ge=0, le=1, description="readings with no echo")


def side_rangers() -> tuple[RangerSpec, RangerSpec]:
    """One ranger on each flank, at mid-length, looking out sideways (left, right)."""
    return (RangerSpec(), RangerSpec(mount_y_m=-0.23, yaw_rad=-math.pi / 2.0))


class RobotSpec(_Frozen):
    drive: MecanumSpec = MecanumSpec()
    camera: CameraSpec = CameraSpec()
    pose_sensor: PoseSensorSpec = PoseSensorSpec()
    depth: DepthSpec = DepthSpec()
    dock: DockSpec = DockSpec()
    rangers: tuple[RangerSpec, ...] = Field(default_factory=side_rangers)
    battery_wh: float = 240.0
    battery_wh_per_m: float = Field(0.5, ge=0, description="drive energy per metre, unloaded")
    battery_wh_per_m_towing: float = Field(1.1, ge=0)
    battery_idle_w: float = Field(15.0, ge=0)
    charge_w: float = Field(300.0, gt=0)


class WheelchairModel(_Frozen):
    """A manual wheelchair model. Frame W: origin mid main axle, x toward the casters."""

    name: str
    caster_spacing_m: float = Field(description="distance between the front caster centres")
    caster_offset_m: float = Field(description="x of the caster axles in W")
    l_v_m: float = Field(description="x of the robot centre in W when docked")
    main_wheel_track_m: float
    main_wheel_radius_m: float = 0.30
    caster_radius_m: float = 0.075
    mass_kg: float = Field(description="chair mass without occupant")
    seat_width_m: float = 0.45


WHEELCHAIR_CATALOG: dict[str, WheelchairModel] = {
    m.name: m
    for m in (
        WheelchairModel(
            name="standard-18",
            caster_spacing_m=0.40,
            caster_offset_m=0.42,
            l_v_m=0.64,
            main_wheel_track_m=0.58,
            mass_kg=16.0,
        ),
        WheelchairModel(
            name="transport-compact",
            caster_spacing_m=0.34,
            caster_offset_m=0.38,
            l_v_m=0.58,
            main_wheel_track_m=0.50,
            main_wheel_radius_m=0.16,
            mass_kg=11.0,
            seat_width_m=0.42,
        ),
        WheelchairModel(
            name="bariatric-22",
            caster_spacing_m=0.50,
            caster_offset_m=0.48,
            l_v_m=0.71,
            main_wheel_track_m=0.70,
            mass_kg=27.0,
            seat_width_m=0.56,
        ),
        WheelchairModel(
            name="extra-wide-26",
            caster_spacing_m=0.62,
            caster_offset_m=0.50,
            l_v_m=0.73,
            main_wheel_track_m=0.80,
            mass_kg=32.0,
            seat_width_m=0.66,
        ),
    )
}
DEFAULT_WHEELCHAIR = "standard-18"
