"""What a map check reports: problems with a rule, a severity, a place and a message,
and the limits the rules hold a map to."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any, Literal

from protocol.lighting import HUE_DRIFT_SIGMAS
from protocol.robot import (
    DOCK_STRAIGHT_APPROACH_M,
    DOCK_STRAIGHT_TOLERANCE_M,
    LANE_HUE_MARGIN_DEG,
    TOW_ARC_RADIUS_GOAL_M,
    TOW_PROVEN_ARC_RADIUS_M,
)

Severity = Literal["error", "warning"]
Rule = Literal["unreachable-station", "towing-yaw", "straight-approach", "arc-radius", "tape-hues"]
RULES: tuple[Rule, ...] = (
    "unreachable-station",
    "towing-yaw",
    "straight-approach",
    "arc-radius",
    "tape-hues",
)

HUE_WARNING_BAND_DEG = 5.0  # [deg] a tape's hue closer than this to another's range warns
TAPES_IN_VIEW_M = 1.0  # [m] tapes this close can share the bird's-eye view (0.85 x 0.58 m)
TOWING_YAW_TOLERANCE_RAD = math.radians(45.0)  # [rad] route heading vs docking yaw at a station


@dataclass(frozen=True, slots=True)
class CheckLimits:
    """The numbers the rules use; the defaults are the agent's (``protocol.robot``)."""

    proven_arc_radius_m: float = TOW_PROVEN_ARC_RADIUS_M  # tighter arcs warn
    arc_radius_floor_m: float = TOW_ARC_RADIUS_GOAL_M  # tighter arcs are errors
    straight_approach_m: float = DOCK_STRAIGHT_APPROACH_M
    straight_tolerance_m: float = DOCK_STRAIGHT_TOLERANCE_M
    hue_margin_deg: float = LANE_HUE_MARGIN_DEG
    hue_warning_band_deg: float = HUE_WARNING_BAND_DEG
    hue_drift_sigmas: float = HUE_DRIFT_SIGMAS
    tapes_in_view_m: float = TAPES_IN_VIEW_M
    towing_yaw_tolerance_rad: float = TOWING_YAW_TOLERANCE_RAD


@dataclass(frozen=True, slots=True)
class Where:
    """The place a problem is at: a station, the lanes involved, a floor point (m)."""

    station: str | None = None
    lanes: tuple[str, ...] = ()
    point: tuple[float, float] | None = None

    def to_json(self) -> dict[str, Any]:
        point = None if self.point is None else [round(self.point[0], 3), round(self.point[1], 3)]
        return {"station": self.station, "lanes": list(self.lanes), "point": point}


@dataclass(frozen=True, slots=True)
class Problem:
    """One finding; ``message`` names the lane, station or point itself."""

    rule: Rule
    severity: Severity
    where: Where
    message: str

    def to_json(self) -> dict[str, Any]:
        return {"rule": self.rule, "where": self.where.to_json(), "message": self.message}

    def __str__(self) -> str:
        return f"{self.severity} {self.rule}: {self.message}"


@dataclass(frozen=True)
class MapCheck:
    """Every problem of one map: errors stop the dispatcher, warnings are told."""

    problems: tuple[Problem, ...] = field(default=())

    @property
    def errors(self) -> list[Problem]:
        return [p for p in self.problems if p.severity == "error"]

    @property
    def warnings(self) -> list[Problem]:
        return [p for p in self.problems if p.severity == "warning"]

    def to_json(self) -> dict[str, list[dict[str, Any]]]:
        return {
            "errors": [p.to_json() for p in self.errors],
            "warnings": [p.to_json() for p in self.warnings],
        }

    def summary(self) -> str:
        """``2 errors, 1 warning``."""
        e, w = len(self.errors), len(self.warnings)
        return f"{e} error{'s' * (e != 1)}, {w} warning{'s' * (w != 1)}"

    def lines(self) -> list[str]:
        """One line per problem, errors first."""
        return [str(p) for p in (*self.errors, *self.warnings)]
