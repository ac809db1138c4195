"""Every parameter of the mission layer (docking, fiducial localisation, executor, watchdog).

Values come from the defaults below, overridden by ``TOWFLEET_MISSION_*``
environment variables or keyword arguments; docs/missions.md explains each
choice. The control gains and comfort limits live in ``AgentSettings``.
"""

from __future__ import annotations

import math

from pydantic import Field
from pydantic_settings import BaseSettings, SettingsConfigDict


class MissionSettings(BaseSettings):
    """Mission-layer settings of one robot agent (SI units, names carry them)."""

    model_config = SettingsConfigDict(env_prefix="TOWFLEET_MISSION_", extra="forbid", frozen=True)

    # --- docking (paper Sec. 2.2.2) ---------------------------------------------------
    dock_approach_m: float = Field(
        default=0.5, gt=0.2, le=2.0, description="pre-dock pose this far ahead of the docking pose"
    )
    dock_align_tolerance_m: float = Field(
        default=0.004, gt=0, description="position tolerance of the pre-dock alignment"
    )
    dock_align_yaw_tolerance_rad: float = Field(default=math.radians(0.4), gt=0)
    dock_reverse_speed_mps: float = Field(
        default=0.08, gt=0, le=0.2, description="creep speed backing onto the casters"
    )
    dock_overshoot_m: float = Field(
        default=0.15, gt=0, description="back up this far past the docking pose looking for casters"
    )
    dock_contact_load_n: float = Field(
        default=15.0, gt=0, description="a pad load above this means the pad touches its caster"
    )
    dock_settle_s: float = Field(default=0.3, ge=0, description="standstill before expanding")
    dock_verify_s: float = Field(default=0.2, ge=0, description="load averaging after hold")
    dock_expand_timeout_s: float = Field(default=12.0, gt=0)
    dock_move_timeout_s: float = Field(default=40.0, gt=0, description="per alignment move")
    dock_max_attempts: int = Field(default=4, ge=1, le=8)
    dock_measure_chair: bool = Field(
        default=True,
        description="face the chair and measure it with the depth camera before backing on "
        "(False: back on blind along the station's pose and search sideways after a miss)",
    )
    dock_realign_approach_m: float = Field(
        default=0.15,
        gt=0.1,
        le=2.0,
        description="after the pads measured the chair off centre, pull out only this far "
        "(the casters 7-9 cm clear of the ramp) before backing on again: less driving, less "
        "pose-sensor drift",
    )
    dock_look_m: float = Field(
        default=0.9, gt=0.5, le=2.0, description="measure the chair from this far ahead of it"
    )
    dock_look_frames: int = Field(
        default=5, ge=1, le=30, description="depth frames merged into one measurement"
    )
    dock_reach_lateral_m: float = Field(
        default=0.20,
        gt=0,
        description="a chair's casters this far to either side of the floor marks are "
        "docked, farther off it waits for staff",
    )
    dock_reach_along_m: float = Field(
        default=0.30, gt=0, description="the same ahead of or behind the marks"
    )
    dock_reach_yaw_rad: float = Field(
        default=math.radians(12.0), gt=0, description="the same for the chair's yaw"
    )
    dock_help_timeout_s: float = Field(
        default=300.0, gt=0, description="wait this long for staff to move a chair, then fail"
    )
    dock_search_step_m: float = Field(
        default=0.04, gt=0, description="lateral step of the search after the casters miss"
    )
    dock_max_offset_m: float = Field(default=0.10, gt=0, description="largest realignment")
    dock_centring_tolerance_m: float = Field(
        default=0.01, gt=0, description="caster offset at first pad contact accepted as centred"
    )
    dock_max_chair_yaw_rad: float = Field(
        default=math.radians(2.0), gt=0, description="chair yaw on the pads accepted for towing"
    )
    caster_tyre_width_m: float = Field(
        default=0.05, gt=0, description="assumed caster tyre width (model identification)"
    )
    undock_clear_m: float = Field(
        default=0.5, gt=0, description="drive this far ahead after retracting"
    )
    retract_timeout_s: float = Field(default=10.0, gt=0)

    # --- fiducial localisation ---------------------------------------------------------
    tags_enabled: bool = Field(default=True, description="use floor fiducials at all")
    tag_sigma_m: float = Field(default=0.006, gt=0, description="tag fix position noise at 0 m")
    tag_sigma_per_m: float = Field(default=0.01, ge=0, description="noise growth with distance")
    tag_yaw_sigma_rad: float = Field(default=math.radians(1.5), gt=0)
    tag_gate_sigmas: float = Field(default=4.0, gt=0, description="Mahalanobis gate on a fix")
    tag_gate_min_m: float = Field(
        default=0.08, gt=0, description="a fix this close is never gated out"
    )
    tag_max_residual_m: float = Field(
        default=0.015, gt=0, description="corner fit residual above this: a misdetection"
    )
    tag_view_margin_m: float = Field(
        default=0.04, ge=0, description="tags predicted this far inside the view are expected"
    )
    tag_roi_margin_px: int = Field(default=24, ge=0, description="detection window padding")
    tag_missing_frames: int = Field(
        default=5, ge=1, description="frames a tag is expected but unseen before it is missing"
    )
    initial_sigma_m: float = Field(default=0.02, gt=0, description="start-pose uncertainty")
    initial_yaw_sigma_rad: float = Field(default=math.radians(1.0), gt=0)

    # --- executor ------------------------------------------------------------------------
    arrive_tolerance_m: float = Field(
        default=0.05, gt=0, description="a station stop counts as arrived within this"
    )
    charge_full_soc: float = Field(default=0.95, gt=0, le=1.0, description="charging ends here")
    safe_stop_decel_mps2: float = Field(
        default=0.4, gt=0, description="pause / safe-point braking, below the comfort limit"
    )
    node_confirm_radius_m: float = Field(
        default=1.5, gt=0, description="tags this close to a node confirm passing it"
    )

    # --- protective field (robot_agent/control/protective_field.py) ---------------------
    protective_field: bool = Field(
        default=True,
        description=(
            "slow down and stop for what the depth camera sees ahead; false: drive on "
            "into what is in the way (a test of the lane stack alone)"
        ),
    )
    blocked_report_s: float = Field(
        default=10.0, gt=0, description="held by an obstacle this long: tell the dispatcher"
    )

    # --- watchdog ------------------------------------------------------------------------
    watchdog_timeout_s: float = Field(
        default=0.3, gt=0, description="control loop silent this long: wheels stopped"
    )
