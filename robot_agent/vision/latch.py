"""``CornerLatch``: freeze image updates through a corner (paper Sec. 3.1.2).

"Once the intersection is detected and the arc is generated, the camera stops
the image update, and the vehicle follows the set of waypoints extracted from
the very last image. The waypoint extraction process resumes when the camera
recognizes a straight line without an intersection."

States and transitions (anything else raises):

    TRACKING --corner seen--------------------------------> FROZEN
    TRACKING --no corner----------------------------------> TRACKING
    FROZEN   --straight lane along the exit, or past T2---> TRACKING
    FROZEN   --anything else------------------------------> FROZEN

Two guards go beyond the paper's sentence, both to keep the arc from being
dropped half way ("discordant waypoints that compel the robot to relocate
immediately to the lane center", as the paper warns): mid-arc the camera
already sees the exit tape as a straight line, so the camera must also have
turned onto the exit (heading within ``release_heading_tol_rad`` of it), and
the tape must start on the exit line (within ``release_offset_m``). Past the
exit tangent point T2 any corner-free lane releases, so a curve that follows
a corner cannot hold the freeze for ever, but only with the camera over the
exit (within ``past_offset_m`` of its line): a towed chair's camera leads the
axle by 1.15 m and swings wide of a tight arc, past T2 along the exit while
still far beside it, where the edge of the view shows the exit tape slanted.
``paper_release=True`` drops both guards: the paper's sentence as written, for
measuring what the guards add (``AgentSettings.corner_release``).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from enum import Enum
from typing import Literal

import numpy as np

from protocol.geometry import FloatArray, Pose2D, wrap_angle
from robot_agent.vision.pipeline import LaneObservation

ARC_DISPLAY_STEP_M = 0.05  # [m] sampling of the arc kept for display


class LatchState(Enum):
    TRACKING = "tracking"
    FROZEN = "frozen"


LatchInput = Literal["corner", "regular", "release", "hold"]
LatchEvent = Literal["none", "froze", "released"]

_TRANSITIONS: dict[tuple[LatchState, LatchInput], LatchState] = {
    (LatchState.TRACKING, "corner"): LatchState.FROZEN,
    (LatchState.TRACKING, "regular"): LatchState.TRACKING,
    (LatchState.FROZEN, "release"): LatchState.TRACKING,
    (LatchState.FROZEN, "hold"): LatchState.FROZEN,
}


class LatchTransitionError(RuntimeError):
    """An input the current latch state does not accept (a programming error)."""


@dataclass(frozen=True, slots=True)
class LatchOutput:
    state: LatchState
    event: LatchEvent
    waypoints_g: FloatArray | None  # a new waypoint set in G (restart at i = 1), None: keep


@dataclass(frozen=True, slots=True)
class _Frozen:
    waypoints_g: FloatArray
    vertex_g: FloatArray
    exit_dir_g: FloatArray
    t2_g: FloatArray
    arc_g: FloatArray  # the virtual arc itself, T1 -> T2, for the dashboard


class CornerLatch:
    """Decides, frame by frame, whether the image may replace the waypoints."""

    def __init__(
        self,
        *,
        release_heading_tol_rad: float = math.radians(25.0),
        release_offset_m: float = 0.10,
        past_offset_m: float = 0.30,
        paper_release: bool = False,
    ) -> None:
        self.release_heading_tol_rad = release_heading_tol_rad
        self.release_offset_m = release_offset_m
        self.past_offset_m = past_offset_m
        self.paper_release = paper_release
        self.state = LatchState.TRACKING
        self._frozen: _Frozen | None = None

    @property
    def frozen_arc_g(self) -> FloatArray | None:
        """The virtual arc being followed (N x 2 in G, T1 -> T2), None outside a corner."""
        return None if self._frozen is None else self._frozen.arc_g

    def reset(self) -> None:
        self.state = LatchState.TRACKING
        self._frozen = None

    def _step(self, symbol: LatchInput) -> None:
        try:
            self.state = _TRANSITIONS[(self.state, symbol)]
        except KeyError:
            raise LatchTransitionError(
                f"corner latch in state {self.state.value} cannot take {symbol!r}"
            ) from None

    def update(self, obs: LaneObservation, g_T_c1: Pose2D) -> LatchOutput:
        """Feed one observation with the camera pose ``G_T_C1`` it was taken at."""
        if self.state is LatchState.TRACKING:
            if obs.corner is not None:
                self._step("corner")
                corner = obs.corner
                rot = Pose2D(0.0, 0.0, g_T_c1.yaw_rad)
                self._frozen = _Frozen(
                    g_T_c1.apply(corner.waypoints),
                    g_T_c1.apply(corner.vertex)[0],
                    rot.apply(corner.exit_dir)[0],
                    g_T_c1.apply(corner.arc.end)[0],
                    g_T_c1.apply(corner.arc.points(ARC_DISPLAY_STEP_M)),
                )
                return LatchOutput(self.state, "froze", self._frozen.waypoints_g)
            self._step("regular")
            fresh = g_T_c1.apply(obs.waypoints_c1) if obs.lane_found else None
            return LatchOutput(self.state, "none", fresh)
        if self._releases(obs, g_T_c1):
            self._step("release")
            self._frozen = None
            return LatchOutput(self.state, "released", g_T_c1.apply(obs.waypoints_c1))
        self._step("hold")
        return LatchOutput(self.state, "none", None)

    def _releases(self, obs: LaneObservation, g_T_c1: Pose2D) -> bool:
        frozen = self._frozen
        if frozen is None or not obs.lane_found or obs.corner is not None:
            return False
        if self.paper_release:
            return obs.straight  # "a straight line without an intersection"
        camera_g = np.array([g_T_c1.x_m, g_T_c1.y_m])
        rel_t2 = camera_g - frozen.t2_g
        beside = abs(float(frozen.exit_dir_g[0] * rel_t2[1] - frozen.exit_dir_g[1] * rel_t2[0]))
        if float(rel_t2 @ frozen.exit_dir_g) > 0.0 and beside <= self.past_offset_m:
            return True  # past the arc, over the exit: the freeze has done its job
        if not obs.straight:
            return False
        # the camera has turned onto the exit, and the straight tape it sees is the exit's
        turned = wrap_angle(g_T_c1.yaw_rad - math.atan2(frozen.exit_dir_g[1], frozen.exit_dir_g[0]))
        rel = g_T_c1.apply(obs.centreline_c1[:1])[0] - frozen.vertex_g
        offset = abs(float(frozen.exit_dir_g[0] * rel[1] - frozen.exit_dir_g[1] * rel[0]))
        return abs(turned) <= self.release_heading_tol_rad and offset <= self.release_offset_m
