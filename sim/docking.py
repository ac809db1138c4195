"""The docking mechanism (paper Sec. 2.2.2): ramp, stopper and the Expander with load cells.

The robot reverses onto a waiting chair that faces its rear (W parallel to R).
When the caster midpoint reaches the ramp edge (x = -body_length/2 in R) the
ramp captures the casters only if their midpoint lies within
``ramp_capture_lateral_m`` of the robot centreline and the chair's relative yaw
within ``ramp_capture_yaw_rad``; otherwise the casters miss. Captured casters
ride up to the stopper; the switch closes when the caster axles reach their rest
position (catalog ``caster_offset_m - l_v_m`` in R, so l_v holds when docked).

The Expander's two pads move apart together (one actuator, a symmetric
linkage) at ``expander_speed_mps`` each, from ``expander_min_span_m`` to
``expander_max_span_m``. A pad touching its caster's inner face compresses:
load = pad_stiffness * compression. Pushing on one side only shoves the chair's
front sideways once the imbalance passes the chair's lateral breakaway force;
so a chair off-centre by a few millimetres self-centres when it rolls freely and
ends with an asymmetric load when it does not (brakes on, heavy occupant).

Deciding to stop is the agent's job (it reads the noisy load cells and commands
"hold"); ``outcome()`` classifies the mechanism's true state on its own, so a
test or report can judge any controller.
"""

from __future__ import annotations

import math
import random
from collections.abc import Iterable
from dataclasses import dataclass
from typing import Literal, NamedTuple, get_args

from protocol.robot import DockSpec
from robot_agent.hardware import DockSensors, ExpanderCommand
from sim.robot_body import Pose, relative
from sim.wheelchair import CASTER_WIDTH_M, Wheelchair

DockOutcomeKind = Literal[
    "engaged", "casters_missed", "end_of_travel_without_load", "asymmetric_load", "incomplete"
]
STOPPER_CONTACT_M = 0.002  # [m] caster axle this close to its rest position closes the switch
PAD_REACH_M = 0.02  # [m] the pads reach casters whose axles are this close to rest
RETRACTED_M = 0.005  # [m] pad travel still counted as retracted
STALL_FORCE_N = 800.0  # [N] actuator force (sum of both pads) at which the pads stop
MIN_GRIP_N = 30.0  # [N] each pad must press this hard for the casters to be held
INTERACTION_MARGIN_M = 0.01  # [m] casters past their rest x are inside the body: ignored


@dataclass(frozen=True, slots=True)
class DockOutcome:
    """How a docking attempt ended, classified from the mechanism's true state."""

    t_s: float
    robot_id: str
    chair_id: str | None
    outcome: DockOutcomeKind
    reason: str
    left_load_n: float
    right_load_n: float
    expander_position_m: float


@dataclass(frozen=True, slots=True)
class DockFault:
    """Mishandled mechanism, e.g. driving off the chair with the Expander out."""

    t_s: float
    robot_id: str
    chair_id: str
    reason: str


class CasterGeometry(NamedTuple):
    """A chair's casters seen from R (true geometry)."""

    mid_x_m: float
    mid_y_m: float
    yaw_rad: float  # W's yaw in R
    left_x_m: float
    left_y_m: float
    right_x_m: float
    right_y_m: float
    rest_x_m: float  # caster-midpoint x at the stopper


def caster_geometry(robot_pose: Pose, chair: Wheelchair) -> CasterGeometry:
    px, py, phi = relative(robot_pose, chair.pose)
    c, s = math.cos(phi), math.sin(phi)
    m = chair.true_model
    off, half = m.caster_offset_m, m.caster_spacing_m / 2.0
    return CasterGeometry(
        px + c * off,
        py + s * off,
        phi,
        px + c * off - s * half,
        py + s * off + c * half,
        px + c * off + s * half,
        py + s * off - c * half,
        m.caster_offset_m - m.l_v_m,
    )


class DockingMechanism:
    """Ramp, stopper switch and Expander of one robot; holds at most one chair."""

    def __init__(
        self, spec: DockSpec, robot_id: str, *, body_length_m: float, body_width_m: float, seed: int
    ) -> None:
        self.spec = spec
        self.robot_id = robot_id
        self.ramp_x_m = -body_length_m / 2.0
        self._half_width_m = body_width_m / 2.0
        self._rng = random.Random(seed)
        self.max_travel_m = (spec.expander_max_span_m - spec.expander_min_span_m) / 2.0
        self.travel_m = 0.0  # each pad's travel from fully retracted
        self.command: ExpanderCommand = "hold"
        self.deck_chair: Wheelchair | None = None
        self.stopper_closed = False
        self.left_load_n = 0.0  # true pad loads
        self.right_load_n = 0.0
        self._noise = (0.0, 0.0)
        self._stalled = False
        self._missed: set[str] = set()  # chairs that missed; ignored until they move clear
        self._last_miss: DockOutcome | None = None
        self._judge_pending = False

    # --- agent-facing -------------------------------------------------------------
    def command_expander(self, command: ExpanderCommand) -> None:
        if command not in get_args(ExpanderCommand):
            raise ValueError(
                f"command_expander: unknown command {command!r}; "
                f"use one of {', '.join(get_args(ExpanderCommand))}"
            )
        if command == "expand" and self.command != "expand":
            self._judge_pending = True
        self.command = command

    def sensors(self) -> DockSensors:
        return DockSensors(
            stopper_closed=self.stopper_closed,
            expander_position_m=self.travel_m,
            expander_end_of_travel=self.end_of_travel,
            left_load_n=self.left_load_n + self._noise[0],
            right_load_n=self.right_load_n + self._noise[1],
        )

    @property
    def end_of_travel(self) -> bool:
        return self.travel_m >= self.max_travel_m - 1e-9

    @property
    def span_m(self) -> float:
        return self.spec.expander_min_span_m + 2.0 * self.travel_m

    @property
    def clamped(self) -> bool:
        """The pads hold the casters: both press at least MIN_GRIP_N at the stopper."""
        return (
            self.deck_chair is not None
            and self.stopper_closed
            and min(self.left_load_n, self.right_load_n) >= MIN_GRIP_N
        )

    # --- physics --------------------------------------------------------------------
    def step(
        self, dt_s: float, t_s: float, robot_pose: Pose, chairs: Iterable[Wheelchair]
    ) -> list[DockOutcome | DockFault]:
        """Advance the Expander, the ramp and the pads by one step; returns events."""
        events: list[DockOutcome | DockFault] = []
        if self._judge_pending and self.command != "expand":
            events.append(self.outcome(t_s))
            self._judge_pending = False
        self._move_pads(dt_s)
        if self.deck_chair is None:
            events.extend(self._watch_ramp(t_s, robot_pose, chairs))
        if self.deck_chair is not None:
            events.extend(self._on_deck(t_s, robot_pose, self.deck_chair))
        else:
            self.stopper_closed = False
            self.left_load_n = self.right_load_n = 0.0
        sigma = self.spec.load_cell_noise_n
        self._noise = (self._rng.gauss(0.0, sigma), self._rng.gauss(0.0, sigma))
        if self._judge_pending and (self.end_of_travel or self._stalled):
            events.append(self.outcome(t_s))
            self._judge_pending = False
        return events

    def _move_pads(self, dt_s: float) -> None:
        step = self.spec.expander_speed_mps * dt_s
        self._stalled = False
        if self.command == "expand":
            if self.left_load_n + self.right_load_n >= STALL_FORCE_N:
                self._stalled = True
            else:
                self.travel_m = min(self.max_travel_m, self.travel_m + step)
        elif self.command == "retract":
            self.travel_m = max(0.0, self.travel_m - step)

    def _watch_ramp(
        self, t_s: float, robot_pose: Pose, chairs: Iterable[Wheelchair]
    ) -> list[DockOutcome]:
        """Capture a chair whose casters reach the ramp, or report how they missed."""
        for chair in chairs:
            if chair.docked_to is not None:
                continue
            geo = caster_geometry(robot_pose, chair)
            touching = self._touches_deck(geo, chair)
            if chair.chair_id in self._missed:
                if not touching:
                    self._missed.discard(chair.chair_id)
                continue
            if not touching:
                continue
            reason = self._capture_failure(geo)
            if reason is None:
                self.deck_chair = chair
                self._last_miss = None
                return []
            return [self._miss(t_s, chair, reason)]
        return []

    def _touches_deck(self, geo: CasterGeometry, chair: Wheelchair) -> bool:
        """A caster is over the deck: between ramp edge and stopper, within the width."""
        half_spacing = chair.true_model.caster_spacing_m / 2.0
        return (
            self.ramp_x_m <= geo.mid_x_m <= geo.rest_x_m + INTERACTION_MARGIN_M
            and abs(geo.mid_y_m) <= self._half_width_m + half_spacing
        )

    def _capture_failure(self, geo: CasterGeometry) -> str | None:
        spec = self.spec
        if self.travel_m > RETRACTED_M:
            return f"Expander not retracted (pads {self.travel_m:.3f} m out): the casters struck the pads"
        if abs(geo.mid_y_m) > spec.ramp_capture_lateral_m:
            side = "left" if geo.mid_y_m > 0 else "right"
            return (
                f"{side} caster lands {abs(geo.mid_y_m) - spec.ramp_capture_lateral_m:.3f} m "
                f"outside the ramp guide (caster midpoint {abs(geo.mid_y_m):.3f} m {side} of the "
                f"robot centreline, capture +-{spec.ramp_capture_lateral_m:.3f} m)"
            )
        if abs(geo.yaw_rad) > spec.ramp_capture_yaw_rad:
            first = "left" if geo.left_x_m > geo.right_x_m else "right"
            return (
                f"chair yawed {math.degrees(geo.yaw_rad):+.1f} deg relative to the robot "
                f"(capture +-{math.degrees(spec.ramp_capture_yaw_rad):.1f} deg): the {first} "
                f"caster reached the ramp {abs(geo.left_x_m - geo.right_x_m):.3f} m ahead"
            )
        return None

    def _miss(self, t_s: float, chair: Wheelchair, reason: str) -> DockOutcome:
        self._missed.add(chair.chair_id)
        self._last_miss = DockOutcome(
            t_s, self.robot_id, chair.chair_id, "casters_missed", reason, 0.0, 0.0, self.travel_m
        )
        return self._last_miss

    def _on_deck(
        self, t_s: float, robot_pose: Pose, chair: Wheelchair
    ) -> list[DockOutcome | DockFault]:
        """Casters on the deck: stopper, pads, or the chair leaving the deck."""
        geo = caster_geometry(robot_pose, chair)
        if geo.mid_x_m < self.ramp_x_m:
            return self._rolled_off(t_s, chair)
        slid = self._capture_failure_on_deck(geo)
        if slid is not None:
            self.deck_chair = None
            return [self._miss(t_s, chair, f"the casters slid off the deck sideways: {slid}")]
        if geo.mid_x_m > geo.rest_x_m:
            # reversing further pushes the chair back: the stopper holds the casters
            push = geo.mid_x_m - geo.rest_x_m
            yaw = robot_pose[2]
            chair.shift(-push * math.cos(yaw), -push * math.sin(yaw))
            geo = caster_geometry(robot_pose, chair)
        self.stopper_closed = geo.mid_x_m >= geo.rest_x_m - STOPPER_CONTACT_M
        self._press(robot_pose, chair, geo)
        return []

    def _capture_failure_on_deck(self, geo: CasterGeometry) -> str | None:
        if abs(geo.mid_y_m) > self.spec.ramp_capture_lateral_m:
            return f"caster midpoint {geo.mid_y_m:+.3f} m off the centreline"
        if abs(geo.yaw_rad) > self.spec.ramp_capture_yaw_rad:
            return f"chair yawed {math.degrees(geo.yaw_rad):+.1f} deg"
        return None

    def _rolled_off(self, t_s: float, chair: Wheelchair) -> list[DockOutcome | DockFault]:
        """The robot drove forward off the casters; with the pads out that is a fault."""
        self.deck_chair = None
        if self.travel_m <= RETRACTED_M:
            return []
        return [
            DockFault(
                t_s,
                self.robot_id,
                chair.chair_id,
                f"drove away with the Expander {self.travel_m:.3f} m out: the pads dragged "
                f"the casters off the deck; retract before driving away",
            )
        ]

    def _pad_compressions(self, geo: CasterGeometry, chair: Wheelchair) -> tuple[float, float]:
        """(left, right) pad compression against the casters' inner faces, metres."""
        if abs(geo.mid_x_m - geo.rest_x_m) > PAD_REACH_M:
            return 0.0, 0.0  # pads sit at the stopper; casters short of it are out of reach
        half_span = self.span_m / 2.0
        left = half_span - (geo.left_y_m - CASTER_WIDTH_M / 2.0)
        right = (geo.right_y_m + CASTER_WIDTH_M / 2.0) + half_span
        return max(0.0, left), max(0.0, right)

    def _press(self, robot_pose: Pose, chair: Wheelchair, geo: CasterGeometry) -> None:
        """Pad loads; an imbalance above the chair's breakaway swings its front sideways.

        Moving the caster pair by d along +y unloads the left pad by k d and loads the
        right one by k d once it touches, so the quasi-static slide that leaves exactly
        the breakaway force F_b as imbalance is d = excess / k up to the right pad's gap,
        then (excess - k gap) / 2k beyond it (mirror image for a leftward shove).
        """
        k = self.spec.pad_stiffness_n_per_m
        left, right = self._pad_compressions(geo, chair)
        imbalance_n = k * (left - right)
        excess_n = abs(imbalance_n) - chair.lateral_breakaway_n()
        if excess_n > 0.0 and chair.docked_to is None:
            half_span = self.span_m / 2.0
            if imbalance_n > 0:  # shoved left: the right pad's gap closes
                gap = max(0.0, -(geo.right_y_m + CASTER_WIDTH_M / 2.0) - half_span)
            else:
                gap = max(0.0, (geo.left_y_m - CASTER_WIDTH_M / 2.0) - half_span)
            slide = excess_n / k if excess_n <= k * gap else gap + (excess_n - k * gap) / (2 * k)
            chair.swing_front(math.copysign(slide, imbalance_n))
            left, right = self._pad_compressions(caster_geometry(robot_pose, chair), chair)
        self.left_load_n, self.right_load_n = k * left, k * right

    def release(self) -> None:
        """The chair tore loose (towing fault): it stays where it is, the pads hold air."""
        if self.deck_chair is not None:
            self._missed.add(self.deck_chair.chair_id)
        self.deck_chair = None
        self.stopper_closed = False
        self.left_load_n = self.right_load_n = 0.0

    # --- judgement --------------------------------------------------------------------
    def outcome(self, t_s: float) -> DockOutcome:
        """Classify the current true state (no controller involved)."""
        left, right, travel = self.left_load_n, self.right_load_n, self.travel_m
        chair = self.deck_chair
        if chair is None:
            if self._last_miss is not None:
                return self._last_miss
            return DockOutcome(
                t_s, self.robot_id, None, "incomplete", "no wheelchair on the deck", 0, 0, travel
            )
        kind, reason = self._judge(chair, left, right)
        return DockOutcome(t_s, self.robot_id, chair.chair_id, kind, reason, left, right, travel)

    def _judge(self, chair: Wheelchair, left: float, right: float) -> tuple[DockOutcomeKind, str]:
        spec = self.spec
        mean = (left + right) / 2.0
        loads = f"left pad {left:.0f} N, right pad {right:.0f} N"
        # the agent stops on noisy readings: within 3 sigma of the threshold counts
        if mean >= spec.load_threshold_n - 3.0 * spec.load_cell_noise_n:
            if abs(left - right) > spec.asymmetry_limit_n:
                return "asymmetric_load", (
                    f"{loads}: difference {abs(left - right):.0f} N exceeds "
                    f"{spec.asymmetry_limit_n:.0f} N (chair could not centre on the pads)"
                )
            return "engaged", f"{loads}, mean {mean:.0f} N at pad span {self.span_m:.3f} m"
        inner_m = chair.true_model.caster_spacing_m - CASTER_WIDTH_M
        if not self.stopper_closed:
            where = "the pads cannot reach the casters: the stopper is open"
        else:
            where = f"caster inner faces are {inner_m:.3f} m apart"
        if self.end_of_travel:
            return "end_of_travel_without_load", (
                f"end of travel at pad span {self.span_m:.3f} m with {loads} "
                f"(mean below {spec.load_threshold_n:.0f} N); {where}"
            )
        return "incomplete", (
            f"Expander stopped at {self.travel_m:.3f} m with {loads}, "
            f"mean {mean:.0f} N below {spec.load_threshold_n:.0f} N; {where}"
        )
