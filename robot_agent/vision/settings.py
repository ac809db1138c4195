"""Every lane-tracing vision parameter in one settings object, with working defaults.

``VisionSettings`` is a pydantic-settings model: values come from arguments or
``TOWFLEET_VISION_*`` environment variables, are validated (a bad value names
the field) and frozen. It hands each stage its own small frozen settings.
"""

from __future__ import annotations

import math

from pydantic import Field, model_validator
from pydantic_settings import BaseSettings, SettingsConfigDict

from protocol.robot import LANE_HUE_MARGIN_DEG
from robot_agent.vision.bev import BevGrid
from robot_agent.vision.centreline import TraceSettings
from robot_agent.vision.corners import CornerSettings
from robot_agent.vision.lane_mask import DEFAULT_S_MIN, DEFAULT_V_MIN
from robot_agent.vision.quantize import KMeansSettings


class VisionSettings(BaseSettings):
    """Parameters of Algorithm 1's image side; defaults suit the shipped maps."""

    model_config = SettingsConfigDict(env_prefix="TOWFLEET_VISION_", frozen=True, extra="forbid")

    # BEV (Eq. 1). 5 mm puts 10 pixels across a 5 cm tape; every pixel stays
    # inside the 640x480 image for the default D435i mount (0.40 m, 40 deg).
    bev_resolution_m: float = Field(default=0.005, gt=0.0005, le=0.05)
    bev_x_min_m: float = Field(default=0.25, gt=0, description="near edge, ahead of C1")
    bev_x_max_m: float = Field(default=1.10, gt=0, description="far edge, ahead of C1")
    bev_half_width_m: float = Field(default=0.29, gt=0, description="lateral extent each side")

    # K-means colour quantisation
    kmeans_k: int = Field(default=8, ge=2, le=32, description="number of colour regions")
    kmeans_max_iter: int = Field(default=10, ge=1)
    kmeans_epsilon: float = Field(default=1.0, gt=0)
    kmeans_attempts: int = Field(default=10, ge=1)
    kmeans_seed: int = 0
    kmeans_seed_min_fraction: float = Field(
        default=0.001, ge=0, lt=0.2, description="share of pixels a colour needs to seed a cluster"
    )
    fast_lut_bits: int = Field(default=5, ge=3, le=7)

    # white balance against the floor, mixed tape/floor clusters dissolved
    # (``palette``), then HSV binarisation (OpenCV units: hue 0..179, s and v
    # 0..255). Balanced floor and glare stay below s_min; shadowed or glare-
    # bleached tape stays above it. The floors act on every lane colour's mask,
    # lowered for a pale tape to half its own saturation and value.
    white_balance: bool = True
    floor_rgb: tuple[int, int, int] = Field(
        default=(206, 204, 197), description="the map's floor tile colour (floor.tile_rgb)"
    )
    wb_max_gain: float = Field(default=1.5, ge=1.0, le=4.0)
    # OpenCV hue units are degrees / 2; the map check holds tapes to the same margin
    hue_margin: int = Field(
        default=round(LANE_HUE_MARGIN_DEG / 2),
        ge=1,
        le=45,
        description="half width of a calibrated hue range",
    )
    s_min: int = Field(
        default=DEFAULT_S_MIN, ge=0, le=255, description="saturation floor of the lane masks"
    )
    v_min: int = Field(
        default=DEFAULT_V_MIN, ge=0, le=255, description="value (brightness) floor of the masks"
    )
    # ours, not the paper's: a lane pixel whose own hue is this far outside the colour's
    # range loses its cluster's verdict (lane_mask.veto_off_hue); None: the cluster decides
    hue_veto_margin: int | None = Field(
        default=6, ge=0, le=45, description="hue units outside the range that veto a lane pixel"
    )
    morph_kernel_px: int = Field(default=3, ge=1, le=15)
    min_blob_area_m2: float = Field(default=0.0015, ge=0, description="smaller blobs are specks")

    # centreline and waypoints
    lane_width_m: float = Field(default=0.05, gt=0)
    trace_step_m: float = Field(default=0.08, gt=0)
    r_m: float = Field(default=0.10, gt=0, description="waypoint spacing r")
    max_waypoints: int = Field(default=10, ge=1, description="the paper's N for a regular lane")

    # corners, the virtual arc and the freeze
    r_arc_m: float = Field(default=0.5, gt=0, description="radius of the virtual arc")
    # taped corners of 45 degrees upward get the virtual arc (issue 13: 45-135 degrees)
    corner_min_turn_deg: float = Field(default=40.0, gt=0, lt=150)
    corner_max_bend_m: float = Field(default=0.26, gt=0)
    exit_extension_m: float = Field(default=0.4, ge=0)
    snap_right_angle_deg: float = Field(
        default=12.0, ge=0, le=30, description="corners within this of 90 deg are taken as square"
    )
    straight_tolerance_m: float = Field(default=0.01, gt=0)
    straight_min_length_m: float = Field(default=0.3, gt=0)

    @model_validator(mode="after")
    def _extent(self) -> VisionSettings:
        if self.bev_x_max_m <= self.bev_x_min_m:
            raise ValueError(
                f"bev_x_max_m ({self.bev_x_max_m}) must exceed bev_x_min_m ({self.bev_x_min_m})"
            )
        if self.trace_step_m <= self.lane_width_m / 2:
            raise ValueError("trace_step_m must exceed half of lane_width_m")
        return self

    def grid(self) -> BevGrid:
        return BevGrid(
            self.bev_resolution_m,
            self.bev_x_min_m,
            self.bev_x_max_m,
            -self.bev_half_width_m,
            self.bev_half_width_m,
        )

    def kmeans(self) -> KMeansSettings:
        return KMeansSettings(
            k=self.kmeans_k,
            max_iter=self.kmeans_max_iter,
            epsilon=self.kmeans_epsilon,
            attempts=self.kmeans_attempts,
            seed=self.kmeans_seed,
            seed_min_fraction=self.kmeans_seed_min_fraction,
            lut_bits=self.fast_lut_bits,
        )

    def trace(self) -> TraceSettings:
        return TraceSettings(step_m=self.trace_step_m, lane_width_m=self.lane_width_m)

    def corner(self) -> CornerSettings:
        return CornerSettings(
            r_arc_m=self.r_arc_m,
            min_turn_rad=math.radians(self.corner_min_turn_deg),
            max_bend_length_m=self.corner_max_bend_m,
            exit_extension_m=self.exit_extension_m,
            snap_right_angle_rad=math.radians(self.snap_right_angle_deg),
        )

    def min_blob_area_px(self) -> float:
        return self.min_blob_area_m2 / self.bev_resolution_m**2
