"""Mecanum-wheel kinematics of the X-configured platform (paper Eq. 5, DESIGN.md frames).

Wheels 1 front-left, 2 front-right, 3 rear-left, 4 rear-right; R_w is the wheel
RADIUS (the paper prints "diameter": a slip) and L = l_x + l_y. With the body
twist xdot_R = (vx, vy, wz) in the robot frame R (x forward, y left):

    Omega = M xdot_R,   M = 1/R_w [[1, -1, -L],
                                   [1,  1,  L],
                                   [1,  1, -L],
                                   [1, -1,  L]]

The paper's printed M has its columns in the order of its own frame (x lateral,
y forward); the rows above are the same wheels in our frames. Forward kinematics
is the pseudo-inverse, xdot_R = M+ Omega, and because M's columns are orthogonal
M+ = (M^T M)^-1 M^T has the closed form used below.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from protocol.geometry import FloatArray
from protocol.robot import MecanumSpec


@dataclass(frozen=True, slots=True)
class WheelCommand:
    """Wheel speeds after saturation and the factor every component was scaled by."""

    wheel_radps: FloatArray  # (4,) order FL, FR, RL, RR
    twist: FloatArray  # (3,) the body twist those wheel speeds realise
    scale: float  # 1.0 when no wheel exceeded its limit


def inverse_matrix(spec: MecanumSpec) -> FloatArray:
    """M (4x3) such that Omega = M xdot_R (paper Eq. 5 in DESIGN.md's frames)."""
    lever_m = spec.half_wheelbase_m + spec.half_track_m
    return (
        np.array(
            [
                [1.0, -1.0, -lever_m],
                [1.0, 1.0, lever_m],
                [1.0, 1.0, -lever_m],
                [1.0, -1.0, lever_m],
            ]
        )
        / spec.wheel_radius_m
    )


def forward_matrix(spec: MecanumSpec) -> FloatArray:
    """M+ (3x4) such that xdot_R = M+ Omega; exact because M^T M is diagonal."""
    lever_m = spec.half_wheelbase_m + spec.half_track_m
    return (
        spec.wheel_radius_m
        / 4.0
        * np.array(
            [
                [1.0, 1.0, 1.0, 1.0],
                [-1.0, 1.0, 1.0, -1.0],
                [-1.0 / lever_m, 1.0 / lever_m, -1.0 / lever_m, 1.0 / lever_m],
            ]
        )
    )


_MATRICES: dict[tuple[float, float, float], tuple[FloatArray, FloatArray]] = {}


def _matrices(spec: MecanumSpec) -> tuple[FloatArray, FloatArray]:
    """(M, M+) of this geometry, built once: every control tick and world step needs them."""
    key = (spec.wheel_radius_m, spec.half_wheelbase_m, spec.half_track_m)
    pair = _MATRICES.get(key)
    if pair is None:
        pair = (inverse_matrix(spec), forward_matrix(spec))
        for m in pair:
            m.flags.writeable = False
        _MATRICES[key] = pair
    return pair


def wheel_speeds(twist: FloatArray, spec: MecanumSpec) -> FloatArray:
    """Omega = M xdot_R for a body twist (vx_mps, vy_mps, wz_radps); returns rad/s."""
    return _matrices(spec)[0] @ _as_twist(twist)


def body_twist(wheel_radps: FloatArray, spec: MecanumSpec) -> FloatArray:
    """xdot_R = M+ Omega: the least-squares body twist of four wheel speeds."""
    wheels = np.asarray(wheel_radps, dtype=np.float64).reshape(4)
    return _matrices(spec)[1] @ wheels


def saturate_twist(twist: FloatArray, spec: MecanumSpec) -> WheelCommand:
    """Scale the whole twist so that no wheel exceeds ``max_wheel_speed_radps``.

    Scaling every component by one factor keeps the direction of motion and the
    instantaneous centre of rotation, so a twist that satisfies the towing
    constraint vy = l_v wz still satisfies it exactly afterwards.
    """
    body = _as_twist(twist)
    wheels = wheel_speeds(body, spec)
    peak = max(map(abs, wheels.tolist()))  # np.max's overhead is most of this call
    scale = 1.0 if peak <= spec.max_wheel_speed_radps else spec.max_wheel_speed_radps / peak
    return WheelCommand(wheel_radps=wheels * scale, twist=body * scale, scale=scale)


def limit_wheel_acceleration(
    wheel_radps: FloatArray, previous_radps: FloatArray, dt_s: float, spec: MecanumSpec
) -> FloatArray:
    """Move from the previous wheel speeds toward the new ones, change scaled uniformly.

    Every wheel changes by the same fraction of its requested change, so if both
    the previous and the requested speeds satisfy a linear constraint (towing),
    the result does too.
    """
    target = np.asarray(wheel_radps, dtype=np.float64).reshape(4)
    previous = np.asarray(previous_radps, dtype=np.float64).reshape(4)
    change = target - previous
    peak = float(np.max(np.abs(change)))
    allowed = spec.max_wheel_accel_radps2 * dt_s
    if peak <= allowed:
        return target
    return previous + change * (allowed / peak)


def _as_twist(twist: FloatArray) -> FloatArray:
    body = np.asarray(twist, dtype=np.float64)
    if body.shape != (3,):
        raise ValueError(f"twist must be (vx_mps, vy_mps, wz_radps), got shape {body.shape}")
    return body
