"""Every gain and limit of the robot agent's control stack, as one settings object.

Values come from the defaults below, overridden by environment variables with the
prefix ``TOWFLEET_AGENT_`` (``TOWFLEET_AGENT_JERK_MAX_MPS3=0.8``) or by keyword
arguments. The comfort limits are chosen and justified in docs/control.md; the
controller gains were tuned on the kinematic tests in tests/robot_agent/control/.
"""

from __future__ import annotations

import math

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict


class AgentSettings(BaseSettings):
    """Control gains and limits of one robot agent (SI units, names carry them)."""

    model_config = SettingsConfigDict(env_prefix="TOWFLEET_AGENT_", extra="forbid", frozen=True)

    # Loop rates.
    control_rate_hz: float = Field(
        default=100.0, gt=0, description="control loop rate (>= 50 Hz; the simulator steps at 100)"
    )
    camera_rate_hz: float = Field(
        default=30.0, gt=0, description="at most this many camera frames processed per second"
    )
    perception_latency_s: float = Field(
        default=0.066,
        ge=0,
        le=0.5,
        description=(
            "a frame's lane observation is applied this long after its stamp (the vision "
            "runs meanwhile on a worker thread); 0: in the tick that reads the frame"
        ),
    )
    perception_process: bool = Field(
        default=False,
        description=(
            "run the lane pipeline in a child process (a second core for vision: threads "
            "of one interpreter take turns); the observations are the same"
        ),
    )

    # Comfort limits for a seated patient (docs/control.md).
    accel_long_max_mps2: float = Field(
        default=0.5, gt=0, description="longitudinal acceleration and braking limit"
    )
    lateral_plan_fraction: float = Field(
        default=0.8,
        gt=0,
        le=1,
        description="share of accel_lat_max the speed plan uses on curves (the rest: transitions)",
    )
    lateral_limit_margin: float = Field(
        default=0.95,
        gt=0,
        le=1,
        description="the limiter holds the seat to this share of accel_lat_max (motor lag)",
    )
    seat_position_fraction: float = Field(
        default=0.5,
        ge=0,
        le=1,
        description="the occupant between the main axle (0) and the casters (1)",
    )
    accel_lat_max_mps2: float = Field(
        default=0.5, gt=0, description="seat lateral acceleration limit, |v_w * omega_w|"
    )
    jerk_max_mps3: float = Field(default=1.0, gt=0, description="longitudinal jerk limit")
    yaw_rate_max_radps: float = Field(default=1.0, gt=0, description="|omega| limit in every mode")
    yaw_accel_max_radps2: float = Field(
        default=2.5, gt=0, description="rate limit on the commanded omega (every controller)"
    )

    yaw_jerk_max_radps3: float = Field(
        default=8.0,
        gt=0,
        description="limit on the change of domega/dt (the seat is ahead of the axle)",
    )

    # Speeds.
    towing_speed_max_mps: float = Field(
        default=0.6, gt=0, description="cruise speed with a patient"
    )
    standalone_speed_max_mps: float = Field(
        default=0.8, gt=0, description="cruise speed without a wheelchair"
    )
    brake_plan_fraction: float = Field(
        default=0.8,
        gt=0,
        le=1,
        description="share of accel_long_max a planned slow-down starts with",
    )
    stop_tolerance_m: float = Field(
        default=0.003, gt=0, description="a stop this close (along the path) counts as reached"
    )
    wheel_speed_margin: float = Field(
        default=0.9, gt=0, le=1, description="share of the wheel speed limit the speed plan may use"
    )

    # The paper's blended-heading controller (Eq. 6, DESIGN.md corrections).
    blend_distance_m: float = Field(default=0.08, gt=0, description="d_0 in k = tanh(|d| / d_0)")
    heading_gain_per_m: float = Field(
        default=4.0,
        gt=0,
        description="towing: omega_w = v_w * gain * heading error (rad/m per rad)",
    )
    towing_advance_lookahead_m: float = Field(
        default=0.4,
        ge=0,
        description="towing: a waypoint closer than this along the lane counts as passed",
    )
    standalone_advance_lookahead_m: float = Field(
        default=0.0, ge=0, description="standalone: the same; 0 is the paper's rule"
    )
    standalone_heading_gain_per_s: float = Field(
        default=4.0, gt=0, description="standalone: wz = gain * (lane direction + offset - yaw)"
    )
    standalone_course_rate_max_radps: float = Field(
        default=3.0, gt=0, description="standalone: how fast the direction of travel may turn"
    )
    standalone_course_accel_max_radps2: float = Field(
        default=30.0, gt=0, description="standalone: and how fast that turn rate may change"
    )
    standalone_heading_offset_rad: float = Field(
        default=0.0, ge=-math.pi, le=math.pi, description="standalone: face this far off the lane"
    )

    # Waypoint memory between frames (control/waypoint_memory.py).
    curve_prediction_m: float = Field(
        default=1.5,
        ge=0,
        description="towing: extend a curving path this far along its end curvature (0: never)",
    )
    curve_prediction_min_curvature_per_m: float = Field(
        default=0.25, gt=0, description="only paths ending tighter than this are extended"
    )
    curve_fit_length_m: float = Field(
        default=0.8, gt=0, description="longest arc at the path's end the curvature is fitted on"
    )

    # Map prior of the lane shape (control/lane_prior.py).
    use_lane_prior: bool = Field(
        default=True,
        description="continue the seen path along the map lane, registered to it",
    )
    lane_prior_extend_m: float = Field(
        default=2.0, ge=0, description="continue the seen path this far along the prior"
    )
    lane_prior_fit_length_m: float = Field(
        default=1.0, gt=0, description="the prior is registered on this much seen lane"
    )
    lane_prior_max_residual_m: float = Field(
        default=0.015, gt=0, description="a registration worse than this r.m.s. is not used"
    )
    lane_prior_max_offset_m: float = Field(
        default=0.3,
        gt=0,
        description="nor one that moves the map lane further than this (the pose drift bound)",
    )

    # Classic Stanley (Hoffmann et al. 2007).
    stanley_gain_per_s: float = Field(
        default=2.0, gt=0, description="k in atan(k e / (k_soft + v))"
    )
    stanley_softening_mps: float = Field(
        default=0.3, gt=0, description="k_soft: keeps the correction finite as v -> 0"
    )
    stanley_max_steer_rad: float = Field(
        default=math.radians(60.0), gt=0, lt=math.pi / 2, description="|delta| limit"
    )

    # Pure pursuit.
    pure_pursuit_lookahead_m: float = Field(
        default=0.6, gt=0, description="L_d, the radius of the look-ahead circle"
    )

    # Image-centre visual servoing.
    servo_offset_gain_per_m2: float = Field(
        default=2.5,
        ge=0,
        description="k_y: omega = v (k_y y_c + k_theta theta_c), y_c lane offset in C1",
    )
    servo_angle_gain_per_m: float = Field(
        default=0.6, ge=0, description="k_theta: weight of the lane angle theta_c in C1"
    )

    # Standalone point-to-pose moves (docking approach).
    pose_position_gain_per_s: float = Field(
        default=1.2, gt=0, description="speed = gain * distance to the goal, before the caps"
    )
    pose_yaw_gain_per_s: float = Field(default=1.5, gt=0, description="wz = gain * yaw error")
    pose_speed_max_mps: float = Field(default=0.4, gt=0, description="translation speed cap")
    pose_reverse_speed_max_mps: float = Field(
        default=0.12, gt=0, description="cap on backing up (onto the wheelchair's casters)"
    )
    pose_accel_max_mps2: float = Field(
        default=0.4, gt=0, description="translation acceleration cap"
    )
    pose_yaw_rate_max_radps: float = Field(default=0.8, gt=0, description="|wz| cap")
    pose_yaw_accel_max_radps2: float = Field(default=1.5, gt=0, description="wz rate limit")
    pose_position_tolerance_m: float = Field(
        default=0.002, gt=0, description="a move ends once this close to the goal position"
    )
    pose_yaw_tolerance_rad: float = Field(
        default=math.radians(0.2), gt=0, description="and this close to the goal heading"
    )

    @model_validator(mode="after")
    def _camera_not_faster_than_control(self) -> AgentSettings:
        if self.camera_rate_hz > self.control_rate_hz:
            raise ValueError(
                f"camera_rate_hz ({self.camera_rate_hz}) must not exceed "
                f"control_rate_hz ({self.control_rate_hz})"
            )
        return self

    @property
    def control_dt_s(self) -> float:
        return 1.0 / self.control_rate_hz

    @property
    def camera_period_s(self) -> float:
        return 1.0 / self.camera_rate_hz
