"""Instant actions: pause and resume, the e-stop latch, and what cancel means right now.

- pause: brake to a stop within the comfort limits and hold; resume continues the
  activity from standstill.
- e-stop: wheels to zero at once (the motor controllers brake at their limit),
  LATCHED: nothing moves until ``release_estop``; after release the robot stays
  paused until someone resumes it on purpose.
- cancel: before pickup the order ends (the pads retract if docking had begun)
  and the robot is free to be sent home; with a patient on board it stops at the
  next safe point and holds, docked, until staff take over: never abandon them.

``Brake`` scales all four wheel speeds by one factor each step, so the direction
of motion (and, towing, the no-slip relation vy = l_v wz) is kept while the speed
falls with a jerk-limited deceleration: a(t) = -min(a_max, j_max t).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal

import numpy as np

from protocol.robot import MecanumSpec
from robot_agent.control.mecanum import body_twist
from robot_agent.hardware import Hardware

CancelPolicy = Literal["end_order", "hold_patient", "ignore"]
STOPPED_MPS = 0.005  # [m/s] below this the robot counts as standing


@dataclass
class Flags:
    """Pause and e-stop as seen by the executor; ``estopped`` is a latch."""

    paused: bool = False
    estopped: bool = False

    @property
    def holding(self) -> bool:
        return self.paused or self.estopped

    def apply(self, action: str) -> bool:
        """Apply pause / resume / estop / release_estop; True if anything changed."""
        before = (self.paused, self.estopped)
        if action == "pause":
            self.paused = True
        elif action == "resume":
            if not self.estopped:  # resume never releases an e-stop
                self.paused = False
        elif action == "estop":
            self.estopped = True
        elif action == "release_estop" and self.estopped:
            self.estopped = False
            self.paused = True  # released, but waiting for an explicit resume
        return before != (self.paused, self.estopped)


def cancel_policy(*, order_active: bool, patient_on_board: bool) -> CancelPolicy:
    """What a cancel does: nothing for a finished order, hold a patient, else end."""
    if not order_active:
        return "ignore"
    return "hold_patient" if patient_on_board else "end_order"


class Brake:
    """Brings the wheels to rest along their current direction, jerk-limited."""

    def __init__(
        self, hardware: Hardware, spec: MecanumSpec, *, decel_mps2: float, jerk_mps3: float
    ) -> None:
        self._hw = hardware
        self._spec = spec
        self._decel = decel_mps2
        self._jerk = jerk_mps3
        self._t_s = 0.0
        self._wheels: np.ndarray | None = None

    def start(self) -> None:
        self._t_s = 0.0
        self._wheels = np.asarray(self._hw.read_wheel_speeds(), dtype=np.float64)

    def step(self, dt_s: float) -> bool:
        """One braking step; True once standing (wheels commanded to zero)."""
        if self._wheels is None:
            self.start()
        assert self._wheels is not None
        twist = body_twist(self._wheels, self._spec)
        speed = math.hypot(float(twist[0]), float(twist[1])) + abs(float(twist[2])) * (
            self._spec.half_wheelbase_m + self._spec.half_track_m
        )
        self._t_s += dt_s
        decel = min(self._decel, self._jerk * self._t_s)
        if speed <= STOPPED_MPS or speed <= decel * dt_s:
            self._wheels = np.zeros(4)
            self._hw.set_wheel_speeds(self._wheels)
            return True
        self._wheels = self._wheels * ((speed - decel * dt_s) / speed)
        self._hw.set_wheel_speeds(self._wheels)
        return False
