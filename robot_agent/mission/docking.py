"""Docking onto a waiting wheelchair and undocking from it (paper Sec. 2.2.2).

The chair waits at the pickup with its casters toward the station's docking pose
(the robot's pose when docked, facing the towing direction). The camera is at the
robot's front and the ramp at its back, so the robot measures the chair first:

0. LOOK: a point-to-pose move to ``dock_look_m`` ahead of the docking pose, facing
   the chair (a run along the lane arrives facing it; a detour round the chair
   arrives facing away and turns here); MEASURE: stand still and fit the caster
   pair to a few depth frames (``chair_survey``, ``chair_look``, ``caster_fit``).
   The docking target is the pose docked to the chair as measured; a chair out
   of reach (or none in view) is reported to staff and the robot holds (BLOCKED)
   until a ``retry_docking`` instant action measures again, or fails after
   ``dock_help_timeout_s``.

Then one attempt:

1. ALIGN: a holonomic point-to-pose move to the pre-dock pose, ``dock_approach_m``
   ahead of the attempt's docking target, facing the towing direction;
2. REVERSE: back straight along that heading at creep speed until the stopper
   switch closes, or ``dock_overshoot_m`` past the target (the casters missed);
3. SETTLE, then EXPAND until the mean pad load passes the threshold, HOLD;
4. VERIFY: average the loads, check the left/right asymmetry and how far the
   pads had to swing the chair (``dock_estimates``).

A miss is retried by measuring again (LOOK from the chair as last measured), an
asymmetric or off-centre grip with the target realigned to the chair as the pads
measured it (pulling out only ``dock_realign_approach_m`` first); after ``dock_max_attempts`` the sequence fails with the reason. End
of travel without load is final: the casters are wider than the pads reach, a
retry cannot help. Without ``dock_measure_chair`` the robot backs on blind along
the station's pose and a miss is retried with a lateral search (0, +s, -s, ...).
Undocking retracts first and drives away only once the pads hold nothing.
"""

from __future__ import annotations

import dataclasses
from typing import Literal

from protocol.geometry import Pose2D
from protocol.robot import WHEELCHAIR_CATALOG
from robot_agent.control.point_to_pose import PointToPoseController, PoseLimits
from robot_agent.hardware import DockSensors
from robot_agent.mission.chair_look import ChairSighting, look_pose
from robot_agent.mission.chair_survey import ChairSurvey, SurveyFailed
from robot_agent.mission.context import MotionContext
from robot_agent.mission.dock_estimates import (
    GripEstimate,
    PadContact,
    estimate_grip,
    pad_span_m,
    realigned_target,
    search_offset_m,
)
from robot_agent.mission.dock_types import AttemptOutcome, DockAttempt, DockPhase, DockResult
from robot_agent.mission.outcomes import Docked, Failed, NeedsStaff
from robot_agent.mission.settings import MissionSettings
from robot_agent.settings import AgentSettings

RETRACTED_M = 0.002  # [m] pad travel counted as fully retracted by the agent
ASYMMETRIC_RETRIES = 2  # asymmetric grips in a row after which realigning is pointless


def dock_pose_limits(agent: AgentSettings, settings: MissionSettings) -> PoseLimits:
    """Point-to-pose limits for docking moves: tight tolerances, creep when reversing."""
    return dataclasses.replace(
        PoseLimits.from_settings(agent),
        position_tolerance_m=settings.dock_align_tolerance_m,
        yaw_tolerance_rad=settings.dock_align_yaw_tolerance_rad,
        reverse_speed_max_mps=min(
            agent.pose_reverse_speed_max_mps, settings.dock_reverse_speed_mps
        ),
    )


class DockingSequence:
    """Tick-driven docking at one station; ``step`` once per control period."""

    def __init__(
        self, ctx: MotionContext, station_pose: Pose2D, *, wheelchair_model: str | None = None
    ) -> None:
        """``wheelchair_model``: the order's model, if it names one (else identified)."""
        self.station_pose = station_pose
        self._hw = ctx.hardware
        self._drive = ctx.drive
        self._dock = ctx.robot.dock
        self._s = ctx.settings
        self._known_model = WHEELCHAIR_CATALOG.get(wheelchair_model) if wheelchair_model else None
        self._mover = PointToPoseController(dock_pose_limits(ctx.agent, ctx.settings))
        self._survey = ChairSurvey(ctx, station_pose, self._known_model)
        self.phase = DockPhase.LOOK if ctx.settings.dock_measure_chair else DockPhase.ALIGN
        self._notice: NeedsStaff | None = None
        self.attempts: list[DockAttempt] = []
        self.result: DockResult | None = None
        self._target = station_pose
        self._timer_s = 0.0
        self._contact: PadContact | None = None
        self._load_sum = (0.0, 0.0, 0)
        self._missed = 0
        self._realigned_to: Pose2D | None = None
        self._approach_m = ctx.settings.dock_approach_m

    @property
    def sightings(self) -> list[ChairSighting]:
        """Every measurement of the chair, for reports."""
        return self._survey.sightings

    @property
    def blocked(self) -> NeedsStaff | None:
        """Why the robot waits for staff, while it does."""
        return self._survey.blocked if self.phase is DockPhase.BLOCKED else None

    @property
    def done(self) -> bool:
        return self.phase in (DockPhase.DOCKED, DockPhase.FAILED)

    def step(self, pose: Pose2D, dt_s: float) -> Docked | Failed | NeedsStaff | None:
        """One control step from the robot's estimated pose in G; the outcome once done."""
        self._timer_s += dt_s
        dock = self._hw.read_dock()
        handler = {
            DockPhase.LOOK: self._survey_step,
            DockPhase.MEASURE: self._survey_step,
            DockPhase.BLOCKED: self._survey_step,
            DockPhase.ALIGN: self._align,
            DockPhase.REVERSE: self._reverse,
            DockPhase.SETTLE: self._settle,
            DockPhase.EXPAND: self._expand,
            DockPhase.VERIFY: self._verify,
            DockPhase.RETRACT: self._retract,
        }.get(self.phase)
        if handler is not None:
            handler(pose, dock, dt_s)
        return self._outcome()

    def _outcome(self) -> Docked | Failed | NeedsStaff | None:
        """Docked or failed with the record of every attempt, NeedsStaff once on the step
        it starts waiting; None while it goes on."""
        if self._notice is not None:
            notice, self._notice = self._notice, None
            return notice
        result = self.result
        if result is None:
            return None
        if self.phase is DockPhase.DOCKED:
            return Docked(result)
        return Failed("dock_failed", result.reason, dock=result)

    def resume(self) -> None:
        """After a pause: moves restart from rest, an interrupted expansion goes on, a
        measurement starts over from standstill."""
        self._mover.reset()
        self._survey.resume()
        if self.phase is DockPhase.EXPAND:
            self._hw.command_expander("expand")

    def retry(self) -> bool:
        """Staff moved the chair (``retry_docking``): measure it again from the station's
        look pose. False, and nothing happens, unless the robot waits for staff."""
        if self.phase is not DockPhase.BLOCKED:
            return False
        self._survey.start(look_pose(self.station_pose, self._s.dock_look_m))
        self.phase = self._survey.phase
        return True

    def abort(self, reason: str) -> None:
        """Stop where it stands (cancel, e-stop): wheels zero, pads retract."""
        self._drive.stop()
        self._hw.command_expander("retract")
        self._finish(False, reason)

    # --- phases -----------------------------------------------------------------------

    def _go(self, phase: DockPhase) -> None:
        self.phase = phase
        self._timer_s = 0.0
        self._mover.reset()

    def _survey_step(self, pose: Pose2D, dock: DockSensors, dt_s: float) -> None:
        """LOOK, MEASURE, BLOCKED (``chair_survey``); a chair in reach is the target."""
        out = self._survey.step(pose, dt_s)
        self.phase = self._survey.phase
        if isinstance(out, SurveyFailed):
            self._fail_now(out.reason)
        elif isinstance(out, NeedsStaff):
            self._notice = out
        elif out is not None:
            if self._known_model is None:
                self._known_model = out.fit.model  # the casters' spacing named it
            self._target = out.dock_target
            self._go(DockPhase.ALIGN)

    def _align(self, pose: Pose2D, dock: DockSensors, dt_s: float) -> None:
        goal = self._target.compose(Pose2D(self._approach_m, 0.0, 0.0))
        out = self._mover.step(pose, goal, dt_s)
        if out.reached:
            self._drive.stop()
            self._go(DockPhase.REVERSE)
        elif self._timer_s > self._s.dock_move_timeout_s:
            self._fail_now(
                f"could not align at the pre-dock pose within {self._s.dock_move_timeout_s:.0f} s "
                f"({out.distance_m * 100:.1f} cm away)"
            )
        else:
            self._drive.twist(out.twist)

    def _reverse(self, pose: Pose2D, dock: DockSensors, dt_s: float) -> None:
        if dock.stopper_closed:
            self._drive.stop()
            self._go(DockPhase.SETTLE)
            return
        goal = self._target.compose(Pose2D(-self._s.dock_overshoot_m, 0.0, 0.0))
        out = self._mover.step(pose, goal, dt_s)
        if out.reached or out.distance_m <= self._s.dock_align_tolerance_m:
            self._drive.stop()
            past = self._s.dock_overshoot_m * 100
            self._missed += 1
            self._end_attempt(
                "casters_missed",
                dock,
                f"casters missed the ramp: backed {past:.0f} cm past the docking pose "
                "and the stopper never closed",
            )
        else:
            self._drive.twist(out.twist)

    def _settle(self, pose: Pose2D, dock: DockSensors, dt_s: float) -> None:
        self._drive.stop()
        if self._timer_s >= self._s.dock_settle_s:
            self._contact = None
            self._hw.command_expander("expand")
            self._go(DockPhase.EXPAND)

    def _expand(self, pose: Pose2D, dock: DockSensors, dt_s: float) -> None:
        self._drive.stop()
        if self._note_contact(dock) and self._stop_at_first_contact(pose, dock):
            return
        mean = (dock.left_load_n + dock.right_load_n) / 2.0
        if mean >= self._dock.load_threshold_n:
            self._hw.command_expander("hold")
            self._load_sum = (0.0, 0.0, 0)
            self._go(DockPhase.VERIFY)
        elif dock.expander_end_of_travel:
            self._hw.command_expander("hold")
            span = pad_span_m(self._dock, dock.expander_position_m)
            self._end_attempt(
                "end_of_travel_without_load",
                dock,
                f"end of travel without load: the pads reached their full span {span:.3f} m "
                f"with left {max(0.0, dock.left_load_n):.0f} N, right "
                f"{max(0.0, dock.right_load_n):.0f} N (mean "
                f"below {self._dock.load_threshold_n:.0f} N); the casters are wider than the "
                "Expander reaches, so it was not retried",
            )
        elif self._timer_s > self._s.dock_expand_timeout_s:
            self._hw.command_expander("hold")
            self._fail_now(
                f"the Expander stalled at {dock.expander_position_m:.3f} m travel with mean "
                f"load {mean:.0f} N after {self._s.dock_expand_timeout_s:.0f} s"
            )

    def _note_contact(self, dock: DockSensors) -> bool:
        """Record the first pad contact; True on the step it happens."""
        if self._contact is not None:
            return False
        touch = self._s.dock_contact_load_n
        left, right = dock.left_load_n > touch, dock.right_load_n > touch
        if left or right:
            side: Literal["left", "right", "both"] = (
                "both" if left and right else ("left" if left else "right")
            )
            self._contact = PadContact(pad_span_m(self._dock, dock.expander_position_m), side)
            return True
        return False

    def _stop_at_first_contact(self, pose: Pose2D, dock: DockSensors) -> bool:
        """One pad touched first: with the chair's model known, the contact span says how
        far off centre the casters sit (dock_estimates Eq. 2) before the pads have pushed
        anything. Off by more than the centring tolerance: hold, back out and realign
        sideways by that much instead of letting the pads swing the chair crooked."""
        model, contact = self._known_model, self._contact
        if model is None or contact is None or contact.side == "both":
            return False
        inner = model.caster_spacing_m - self._s.caster_tyre_width_m
        magnitude = max(0.0, (inner - contact.span_m) / 2.0)
        offset = magnitude if contact.side == "right" else -magnitude
        if magnitude <= self._s.dock_centring_tolerance_m:
            return False
        self._hw.command_expander("hold")
        self._realigned_to = pose.compose(Pose2D(0.0, offset, 0.0))
        self._end_attempt(
            "off_centre",
            dock,
            f"chair off centre: the {contact.side} pad touched first, casters "
            f"{offset * 100:+.1f} cm off; realigning before the pads push it",
        )
        return True

    def _verify(self, pose: Pose2D, dock: DockSensors, dt_s: float) -> None:
        self._drive.stop()
        left, right, n = self._load_sum
        self._load_sum = (left + dock.left_load_n, right + dock.right_load_n, n + 1)
        if self._timer_s < self._s.dock_verify_s:
            return
        n += 1
        left, right = self._load_sum[0] / n, self._load_sum[1] / n
        grip = estimate_grip(
            self._dock,
            travel_m=dock.expander_position_m,
            left_load_n=left,
            right_load_n=right,
            contact=self._contact,
            model=self._known_model,
            tyre_width_m=self._s.caster_tyre_width_m,
        )
        self._judge_grip(pose, dock, grip, left, right)

    def _judge_grip(
        self, pose: Pose2D, dock: DockSensors, grip: GripEstimate, left: float, right: float
    ) -> None:
        loads = f"left pad {left:.0f} N, right pad {right:.0f} N"
        if self._known_model is None:
            # identified from the pad span: from now on a first contact tells the offset
            self._known_model = grip.model
        if abs(left - right) > self._dock.asymmetry_limit_n:
            self._realigned_to = realigned_target(pose, grip)
            self._end_attempt(
                "asymmetric_load",
                dock,
                f"asymmetric load: {loads}, difference {abs(left - right):.0f} N over "
                f"{self._dock.asymmetry_limit_n:.0f} N (casters {grip.offset_m * 100:+.1f} cm "
                "off centre)",
                loads=(left, right),
            )
        elif abs(grip.chair_yaw_rad) > self._s.dock_max_chair_yaw_rad:
            self._realigned_to = realigned_target(pose, grip)
            self._end_attempt(
                "off_centre",
                dock,
                f"chair off centre: casters met the pads {grip.offset_at_contact_m * 100:+.1f} cm "
                f"off and swung {abs(grip.chair_yaw_rad) * 57.2958:.1f} deg on centring",
                loads=(left, right),
            )
        else:
            self._record("engaged", left, right, f"{loads} at pad span "
                         f"{pad_span_m(self._dock, dock.expander_position_m):.3f} m")  # fmt: skip
            self.result = DockResult(
                True, tuple(self.attempts), self._summary("docked"), grip.model, grip
            )
            self.phase = DockPhase.DOCKED

    def _retract(self, pose: Pose2D, dock: DockSensors, dt_s: float) -> None:
        self._drive.stop()
        if dock.expander_position_m <= RETRACTED_M:
            self._hw.command_expander("hold")
            self._next_attempt(pose)
        elif self._timer_s > self._s.retract_timeout_s:
            self._fail_now(
                f"the Expander did not retract within {self._s.retract_timeout_s:.0f} s "
                f"({dock.expander_position_m:.3f} m out)"
            )

    # --- attempts ---------------------------------------------------------------------

    def _record(self, outcome: AttemptOutcome, left: float, right: float, reason: str) -> None:
        rel = self.station_pose.inverse().compose(self._target)
        self.attempts.append(
            DockAttempt(len(self.attempts) + 1, rel.y_m, rel.yaw_rad, outcome, left, right, reason)
        )

    def _end_attempt(
        self,
        outcome: AttemptOutcome,
        dock: DockSensors,
        reason: str,
        *,
        loads: tuple[float, float] | None = None,
    ) -> None:
        left, right = loads if loads is not None else (dock.left_load_n, dock.right_load_n)
        self._record(outcome, left, right, reason)
        asymmetric = sum(a.outcome == "asymmetric_load" for a in self.attempts)
        if outcome == "end_of_travel_without_load":
            self._hw.command_expander("retract")
            self._finish(False, self._summary("docking failed"))
        elif asymmetric >= ASYMMETRIC_RETRIES:
            # realigning cannot centre a chair that will not slide: tell the staff why
            self._hw.command_expander("retract")
            self._finish(
                False,
                self._summary("docking failed")
                + "; the chair does not centre on the pads: release its parking brakes",
            )
        elif len(self.attempts) >= self._s.dock_max_attempts:
            self._hw.command_expander("retract")
            self._finish(False, self._summary("docking failed"))
        else:
            self._hw.command_expander("retract")
            self._go(DockPhase.RETRACT)

    def _next_attempt(self, pose: Pose2D) -> None:
        self._approach_m = self._s.dock_approach_m
        if self._realigned_to is not None:
            target = self._realigned_to
            self._realigned_to = None
            if self._s.dock_measure_chair:
                # the pads measured the chair: pull out just clear of it, shift, back on
                self._approach_m = self._s.dock_realign_approach_m
        elif self._s.dock_measure_chair:
            # missed: measure again, from in front of the chair as last measured
            self._survey.start(look_pose(self._target, self._s.dock_look_m))
            self.phase = self._survey.phase
            return
        else:
            first = self.attempts[0] if self.attempts else None
            base = self.station_pose.compose(
                Pose2D(0.0, first.lateral_offset_m if first else 0.0, 0.0)
            )
            offset = search_offset_m(self._missed, self._s.dock_search_step_m)
            target = base.compose(Pose2D(0.0, offset, 0.0))
        # a realignment moves at most dock_max_offset_m sideways from where the chair
        # should be: the station's pose, or the chair as the depth camera measured it
        base = self.sightings[-1].dock_target if self.sightings else self.station_pose
        rel = base.inverse().compose(target)
        limit = self._s.dock_max_offset_m
        clipped = Pose2D(rel.x_m, max(-limit, min(limit, rel.y_m)), rel.yaw_rad)
        self._target = base.compose(clipped)
        self._go(DockPhase.ALIGN)

    def _fail_now(self, reason: str) -> None:
        self._drive.stop()
        self._hw.command_expander("retract")
        self._finish(False, f"docking failed: {reason}")

    def _finish(self, success: bool, reason: str) -> None:
        self.result = DockResult(success, tuple(self.attempts), reason, None, None)
        self.phase = DockPhase.DOCKED if success else DockPhase.FAILED

    def _summary(self, head: str) -> str:
        n = len(self.attempts)
        tries = "; ".join(
            f"#{a.index} at {a.lateral_offset_m * 100:+.1f} cm: {a.reason}" for a in self.attempts
        )
        return f"{head} after {n} attempt{'s' if n != 1 else ''}: {tries}"
