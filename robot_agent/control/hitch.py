"""Where the gripped chair sits on the pads: the hitch R_T_W, estimated while towing.

DESIGN.md's towing relation xdot_R = A c_w assumes the chair is gripped straight:
W parallel to R with its origin at (-l_v, 0) in R. A chair parked a few degrees
yawed is gripped that way (the pads centre the casters, not the chair's yaw),
so in general the W origin sits at p = (p_x, p_y) in R and W is yawed by phi.
The main wheels still forbid any lateral velocity of the W origin, so the robot
twist that moves the chair with c_w = (v_w, omega_w) is

    xdot_R = (v_w cos phi + omega_w p_y,  v_w sin phi - omega_w p_x,  omega_w)     (1)

(velocity of the W origin along W's x, plus omega x (R origin - W origin)); for
phi = 0, p = (-l_v, 0) it is A c_w. Driving A c_w with a crooked chair asks the
main axle to slide sideways at v_w sin phi, which loads the pads until the
casters tear out (about 5 deg at the towing cruise speed).

phi is observable from the robot's own motion: whatever the wheels ask, the W
origin moves along W's x only, so over a short interval its displacement d in R
(from the pose sensor, at the hitch point p) points along phi plus half the
interval's rotation (the chord of the arc):

    tan(phi) ~ d_y / d_x   after rotating d back by dtheta / 2                (2)

``HitchEstimator`` fits (2) by least squares over the distance driven (each
sample weighted by d_x^2 / |d|, older ones forgotten over ``memory_m``), starting
from the docking's estimate (the pads' swing, ``dock_estimates``) as a prior
worth ``prior_m`` of travel. Pose-sensor drift is a random walk of about 1 cm
per sqrt(m), so a metre of towing pins phi to about half a degree.
"""

from __future__ import annotations

import math

import numpy as np

from protocol.geometry import FloatArray, Pose2D

SAMPLE_PERIOD_S = 0.1  # [s] displacement samples this far apart (sensor noise ~ mm)
MIN_SAMPLE_M = 0.01  # [m] shorter displacements (standing, pivoting) carry no yaw
MAX_HITCH_YAW_RAD = math.radians(12.0)  # the ramp captures casters within +-8 deg


def straight_hitch(l_v_m: float) -> Pose2D:
    """R_T_W of a chair gripped straight (DESIGN.md): W origin l_v behind the robot."""
    return Pose2D(-l_v_m, 0.0, 0.0)


def hitch_from_grip(
    l_v_m: float, caster_offset_m: float, offset_m: float, chair_yaw_rad: float
) -> Pose2D:
    """R_T_W from the casters' midpoint offset ``offset_m`` (R's y) and the chair's yaw.

    The caster midpoint rests at (c - l_v, m) in R; W's origin lies c behind it along
    W's x: p = (c - l_v - c cos phi, m - c sin phi).
    """
    c = caster_offset_m
    return Pose2D(
        c - l_v_m - c * math.cos(chair_yaw_rad),
        offset_m - c * math.sin(chair_yaw_rad),
        chair_yaw_rad,
    )


def hitched_towing_twist(speed_mps: float, yaw_rate_radps: float, r_t_w: Pose2D) -> FloatArray:
    """Eq. (1): the robot twist that moves a chair gripped at ``r_t_w`` without slip."""
    c, s = math.cos(r_t_w.yaw_rad), math.sin(r_t_w.yaw_rad)
    return np.array(
        [
            speed_mps * c + yaw_rate_radps * r_t_w.y_m,
            speed_mps * s - yaw_rate_radps * r_t_w.x_m,
            yaw_rate_radps,
        ]
    )


def axle_slip_mps(twist: FloatArray, r_t_w: Pose2D) -> float:
    """Lateral velocity of the W origin (along W's y) for robot twist ``twist``: 0 = no slip."""
    vx, vy, wz = (float(v) for v in np.asarray(twist, dtype=np.float64).reshape(3))
    c, s = math.cos(r_t_w.yaw_rad), math.sin(r_t_w.yaw_rad)
    return -s * vx + c * vy + (r_t_w.x_m * c + r_t_w.y_m * s) * wz


class HitchEstimator:
    """Least-squares fit of the chair's yaw on the pads from the robot's motion, Eq. (2)."""

    def __init__(
        self,
        prior: Pose2D,
        *,
        caster_offset_m: float,
        prior_m: float = 0.1,
        memory_m: float = 6.0,
    ) -> None:
        self._c = caster_offset_m
        # caster midpoint in R: fixed by the stopper (x) and the pads (y)
        self._mid = (
            prior.x_m + caster_offset_m * math.cos(prior.yaw_rad),
            prior.y_m + caster_offset_m * math.sin(prior.yaw_rad),
        )
        self._memory_m = memory_m
        self._sxx = prior_m
        self._sxy = prior_m * math.tan(prior.yaw_rad)
        self._last: tuple[float, Pose2D] | None = None
        self.samples = 0
        self.distance_m = 0.0
        self.r_t_w = prior

    @property
    def yaw_rad(self) -> float:
        return self.r_t_w.yaw_rad

    def restart(self) -> None:
        """Forget the last pose (after a gap in the readings); the fit is kept."""
        self._last = None

    def update(self, stamp_s: float, robot_pose: Pose2D) -> Pose2D:
        """Feed the robot pose G_T_R at ``stamp_s``; returns the current R_T_W."""
        last = self._last
        if last is None:
            self._last = (stamp_s, robot_pose)
            return self.r_t_w
        if stamp_s - last[0] < SAMPLE_PERIOD_S:
            return self.r_t_w
        self._last = (stamp_s, robot_pose)
        step = last[1].inverse().compose(robot_pose)  # R(t1) in R(t0)
        p = self.r_t_w
        moved = step.apply(np.array([[p.x_m, p.y_m]]))[0] - np.array([p.x_m, p.y_m])
        half = -step.yaw_rad / 2.0  # the chord of the arc: undo half the turn
        dx = math.cos(half) * moved[0] - math.sin(half) * moved[1]
        dy = math.sin(half) * moved[0] + math.cos(half) * moved[1]
        length = math.hypot(dx, dy)
        if length < MIN_SAMPLE_M:
            return self.r_t_w
        forget = math.exp(-length / self._memory_m)
        # weights dx^2 / length: a metre of straight travel weighs a metre
        self._sxx = forget * self._sxx + dx * dx / length
        self._sxy = forget * self._sxy + dx * dy / length
        self.samples += 1
        self.distance_m += length
        yaw = max(-MAX_HITCH_YAW_RAD, min(MAX_HITCH_YAW_RAD, math.atan(self._sxy / self._sxx)))
        c = self._c
        self.r_t_w = Pose2D(self._mid[0] - c * math.cos(yaw), self._mid[1] - c * math.sin(yaw), yaw)
        return self.r_t_w
