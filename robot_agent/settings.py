"""Every gain and limit of the robot agent's control stack, as one settings object.

Values come from the defaults below, overridden by environment variables with the
prefix ``TOWFLEET_AGENT_`` (``TOWFLEET_AGENT_JERK_MAX_MPS3=0.8``) or by keyword
arguments. The comfort limits are chosen and justified in docs/control.md; the
controller gains were tuned on the kinematic tests in tests/robot_agent/control/.

``AgentSettings.paper_exact()`` is paper Algorithm 1 as published (with only the
slips DESIGN.md corrects): each of our additions to it is a field here, off in that
profile, so ``towfleet trace --paper --set FIELD=VALUE`` measures one addition alone
(docs/benchmarks.md).
"""

from __future__ import annotations

import math
from typing import Any, Literal

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

# the lane-tracking laws of control/controllers.py (defined here, below every module)
ControllerName = Literal["paper", "stanley", "pure-pursuit", "visual-servo", "preview"]
CONTROLLER_NAMES: tuple[ControllerName, ...] = (
    "paper",
    "stanley",
    "pure-pursuit",
    "visual-servo",
    "preview",
)
CornerRelease = Literal["guarded", "paper"]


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

    # Which lane-tracking law follows the lane (control/controllers.py).
    towing_controller: ControllerName = Field(
        default="preview",
        description=(
            "the law towing a chair: the axle on the path with its curvature fed forward "
            "(control/path_preview.py); 'paper' is the paper's blended heading"
        ),
    )
    standalone_controller: ControllerName = Field(
        default="paper", description="the law driving without a chair"
    )

    # Our additions to Algorithm 1, each off in paper_exact() (docs/benchmarks.md).
    waypoint_memory: bool = Field(
        default=True,
        description=(
            "keep the waypoints already seen between frames (False: each image's waypoints "
            "replace the list, Algorithm 1)"
        ),
    )
    drift_compensation_gain: float = Field(
        default=1.0,
        ge=0,
        le=1,
        description=(
            "towing, each frame that sees the lane moves the held waypoints this share of the way "
            "onto its own placement of the tape: the pose drift since the last frame "
            "(1: the whole increment; 0: off, the held points stay where they were seen)"
        ),
    )
    speed_profile: bool = Field(
        default=True,
        description=(
            "slow for the curvature ahead and for a steering demand beyond the lateral "
            "limit (False: constant cruise speed, the paper's v_w)"
        ),
    )
    corner_release: CornerRelease = Field(
        default="guarded",
        description=(
            "when a corner's freeze ends: 'paper' at the first straight lane without an "
            "intersection; 'guarded' also needs the camera turned onto the exit (vision/latch.py)"
        ),
    )

    image_line_on_straights: bool = Field(
        default=False,
        description=(
            "towing, the settings' law: where the view shows one straight tape, no corner is "
            "being rounded and the path ahead is straight and agrees with it, hold the axle "
            "on the line the current image measures (control/image_line.py), not on the "
            "waypoints the pose readings placed; opt-in until the demo ride of seed 5 "
            "(11 cm r.m.s. with it, 2.1 cm without) is understood (docs/control.md)"
        ),
    )

    straight_path_tolerance_m: float = Field(
        default=0.02, gt=0, description="the path ahead counts as straight within this of a line"
    )
    tight_arc_controller: ControllerName | None = Field(
        default=None,
        description="towing: the law on arcs tighter than tight_arc_curvature_per_m (None: the same)",
    )
    corner_controller: ControllerName | None = Field(
        default="paper",
        description=(
            "towing, the settings' law: the law on a sharp corner's virtual arc (the "
            "paper's, built for it; None: the same law everywhere)"
        ),
    )
    tight_arc_curvature_per_m: float = Field(
        default=1.2, gt=0, description="a path this curved near the chair is a tight arc"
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

    # Path following with curvature preview (control/path_preview.py).
    preview_lateral_gain_per_m2: float = Field(
        default=10.0, gt=0, description="k_e: e'' + k_psi e' + k_e e = 0 in distance (1/m^2)"
    )
    preview_heading_gain_per_m: float = Field(
        default=5.0, gt=0, description="k_psi: the heading error's weight (1/m)"
    )
    preview_time_s: float = Field(
        default=0.25,
        ge=0,
        description="the curvature is fed forward v * this ahead of the axle (the shaped lag)",
    )
    preview_window_m: float = Field(
        default=0.2, gt=0, description="the fed-forward curvature is averaged over this much path"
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

    @classmethod
    def paper_exact(cls, **overrides: Any) -> AgentSettings:
        """Algorithm 1 as the paper describes it: vision-only waypoints from each new
        image, no map prior, no waypoint memory, no curve prediction, the paper's
        advance rule and corner release, constant speed; ``overrides`` on top."""
        return cls(**{**PAPER_EXACT, **overrides})

    @property
    def control_dt_s(self) -> float:
        return 1.0 / self.control_rate_hz

    @property
    def camera_period_s(self) -> float:
        return 1.0 / self.camera_rate_hz


PAPER_EXACT: dict[str, Any] = {
    "towing_controller": "paper",
    "standalone_controller": "paper",
    "waypoint_memory": False,
    "drift_compensation_gain": 0.0,
    "use_lane_prior": False,
    "curve_prediction_m": 0.0,
    "towing_advance_lookahead_m": 0.0,
    "standalone_advance_lookahead_m": 0.0,
    "speed_profile": False,
    "corner_release": "paper",
    "image_line_on_straights": False,
    "tight_arc_controller": None,
    "corner_controller": None,
}
"""The settings ``AgentSettings.paper_exact()`` changes: each is one of our additions."""
