"""Path following at the chair axle with the path's curvature fed forward ahead.

Towing, the W origin (the main axle's midpoint) is a unicycle: it has no lateral
velocity, so with the foot f of the axle on the waypoint path, s its arc length,
e the signed distance of the axle from the path (left positive), psi_p the path's
direction at f and e_psi = wrap(psi - psi_p), per metre travelled

    de/ds = sin(e_psi),     de_psi/ds = omega / v - kappa(s).

The law cancels the path's turning and steers both errors to zero:

    omega = v (kappa_ff - k_psi wrap(e_psi - theta_e)),   theta_e = -atan(k_e e / k_psi)

Near the path (theta_e ~ -k_e e / k_psi) that is e'' + k_psi e' + k_e e = 0 in
distance, linear in e: the blended heading of the paper's Eq. 6 pulls toward the
lane in proportion to |d| d, so its last centimetres converge slowly, and aiming
at a waypoint ahead cuts every arc shorter than its look-ahead (on an arc of
radius R < L no waypoint lies L ahead along its own tangent, so the target jumps
to the exit). Far from it the approach angle theta_e saturates at 90 degrees.

kappa_ff is the path's mean curvature over ``window_m`` centred ``preview_m``
ahead of the foot: the heading change of the chords over that stretch divided
by its length, which averages the waypoints' noise. The yaw rate cannot step
(the shared limits shape omega within the yaw acceleration, yaw jerk and the
seat's lateral acceleration, limits.py), so the curvature of an arc's entry is
fed forward ``preview_m`` = v tau early, about half the shaped rise of omega:
the turn then starts as far before the arc's tangent point as it ends after it.
"""

from __future__ import annotations

import math

import numpy as np

from protocol.geometry import FloatArray, PolylineProjector, wrap_angle


def path_frame(
    reference_xy: FloatArray, waypoints_g: FloatArray
) -> tuple[float, float, FloatArray, FloatArray]:
    """(e, s, s_mid, heading_mid): the signed distance of the reference point from the
    polyline (left positive), the arc length of its foot (negative before the first
    waypoint: the first chord's line continued back), and the chords' midpoints'
    arc lengths with the chords' unwrapped directions (the tangent there)."""
    pts = np.asarray(waypoints_g, dtype=np.float64).reshape(-1, 2)
    if len(pts) < 2:
        raise ValueError(f"path following needs at least two waypoints, got {len(pts)}")
    chords = np.diff(pts, axis=0)
    lengths = np.linalg.norm(chords, axis=1)
    keep = lengths > 1e-9
    if not keep.any():
        raise ValueError("path following needs two distinct waypoints")
    pts = np.vstack([pts[:1], pts[1:][keep]])
    chords, lengths = chords[keep], lengths[keep]
    ref = np.asarray(reference_xy, dtype=np.float64)
    e, s, _ = PolylineProjector(pts).project(ref)
    s_mid = np.cumsum(lengths) - lengths / 2.0
    heading = np.unwrap(np.arctan2(chords[:, 1], chords[:, 0]))
    # before the first waypoint (the path starts in the view, ahead of a towed chair)
    # the path is the line through its first chord, not its first point
    rel = ref - pts[0]
    t0 = chords[0] / lengths[0]
    along = float(rel @ t0)
    if along < 0.0:
        e, s = float(t0[0] * rel[1] - t0[1] * rel[0]), along
    return e, s, s_mid, heading


def path_heading(s_m: float, s_mid: FloatArray, heading_mid: FloatArray) -> float:
    """The path's direction at arc length s, interpolated between chord midpoints
    (continuous, unlike a chord's own direction, which jumps at every waypoint)."""
    return float(np.interp(s_m, s_mid, heading_mid))


def mean_curvature(
    s_m: float, s_mid: FloatArray, heading_mid: FloatArray, *, window_m: float
) -> float:
    """kappa over [s - w/2, s + w/2]: the heading change across it over w."""
    half = window_m / 2.0
    a = path_heading(s_m - half, s_mid, heading_mid)
    b = path_heading(s_m + half, s_mid, heading_mid)
    return (b - a) / window_m


def preview_yaw_rate(
    heading_rad: float,
    cross_track_m: float,
    path_heading_rad: float,
    kappa_ff_per_m: float,
    speed_mps: float,
    *,
    lateral_gain_per_m2: float,
    heading_gain_per_m: float,
) -> tuple[float, float]:
    """(omega, heading error): omega = v (kappa_ff - k_psi wrap(e_psi - theta_e))."""
    e_psi = wrap_angle(heading_rad - path_heading_rad)
    approach = -math.atan(lateral_gain_per_m2 * cross_track_m / heading_gain_per_m)
    error = wrap_angle(e_psi - approach)
    return speed_mps * (kappa_ff_per_m - heading_gain_per_m * error), error
