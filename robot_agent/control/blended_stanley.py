"""The paper's blended-heading ("Stanley") controller and its waypoint advance rule.

Paper Sec. 3.2, Eq. 6, with DESIGN.md's corrections. For the reference point x
(the wheelchair axle origin when towing, the robot centre standalone) and the
target waypoint p_i with lane direction psi_2 there:

    psi_1   = atan2(p_i - x)                          direction to the waypoint
    d       = |p_i - x| sin(psi_1 - psi_2)            signed cross-track distance
    k       = tanh(|d| / d_0)                         in [0, 1), symmetric in d
    psi_des = psi_2 + k wrap(psi_1 - psi_2)           blend through the wrapped difference

The paper's k(d) = 0.5 (1 + tanh d) is not symmetric in d and has no length
scale, and blending raw angles breaks across +-pi; both are replaced as above.
Far from the lane (k -> 1) the chair heads for the waypoint; on the lane (k -> 0)
it heads along the lane.

The heading error becomes a yaw rate per metre travelled, omega_w = v_w g e,
so the path drawn does not depend on speed and a stopped chair is never spun in
place (the paper gives no gain; this choice is ours, docs/control.md).

Advance rule: move to p_{i+1} once |wrap(psi_2 - psi_1)| > pi/2, i.e. once x has
crossed the line through p_i perpendicular to the lane.
"""

from __future__ import annotations

import math

from protocol.geometry import FloatArray, wrap_angle


def _difference(a_xy: FloatArray, b_xy: FloatArray) -> tuple[float, float]:
    """a - b of two 2D points as Python floats (the same sums as on arrays, cheaper)."""
    return float(a_xy[0]) - float(b_xy[0]), float(a_xy[1]) - float(b_xy[1])


def target_direction(reference_xy: FloatArray, waypoint_xy: FloatArray) -> float:
    """psi_1: the direction from the reference point to the target waypoint."""
    dx, dy = _difference(waypoint_xy, reference_xy)
    return math.atan2(dy, dx)


def cross_track_distance(
    reference_xy: FloatArray, waypoint_xy: FloatArray, lane_yaw_rad: float
) -> float:
    """d = |p_i - x| sin(psi_1 - psi_2) (paper Eq. 6).

    Written as the cross product t x (p_i - x) with t the lane direction, which is
    the same number without the atan2: the distance from x to the line through
    p_i along the lane, positive when x lies to the RIGHT of the lane.
    """
    dx, dy = _difference(waypoint_xy, reference_xy)
    return math.cos(lane_yaw_rad) * dy - math.sin(lane_yaw_rad) * dx


def blend_weight(cross_track_m: float, blend_distance_m: float) -> float:
    """k(d) = tanh(|d| / d_0): 0 on the lane, toward 1 far from it (DESIGN.md)."""
    return math.tanh(abs(cross_track_m) / blend_distance_m)


def blended_heading(target_dir_rad: float, lane_yaw_rad: float, weight: float) -> float:
    """psi_des = psi_2 + k wrap(psi_1 - psi_2), wrapped to [-pi, pi) (paper Eq. 6)."""
    return wrap_angle(lane_yaw_rad + weight * wrap_angle(target_dir_rad - lane_yaw_rad))


def desired_heading(
    reference_xy: FloatArray, waypoint_xy: FloatArray, lane_yaw_rad: float, blend_distance_m: float
) -> tuple[float, float]:
    """(psi_des, d) for one reference point and target waypoint."""
    psi_1 = target_direction(reference_xy, waypoint_xy)
    d = cross_track_distance(reference_xy, waypoint_xy, lane_yaw_rad)
    return blended_heading(psi_1, lane_yaw_rad, blend_weight(d, blend_distance_m)), d


def heading_yaw_rate(heading_error_rad: float, speed_mps: float, gain_per_m: float) -> float:
    """omega_w = v_w * g * e: the heading error turned into a yaw rate per metre travelled."""
    return speed_mps * gain_per_m * heading_error_rad


def waypoint_passed(
    reference_xy: FloatArray, waypoint_xy: FloatArray, lane_yaw_rad: float, lookahead_m: float = 0.0
) -> bool:
    """The paper's update rule |wrap(psi_2 - psi_1)| > pi/2, with an optional lookahead.

    |wrap(psi_2 - psi_1)| > pi/2 holds exactly when the along-lane component of
    p_i - x is negative: x has crossed the line through p_i perpendicular to the
    lane. ``lookahead_m`` > 0 moves that line back toward the robot, so a waypoint
    closer than the lookahead counts as passed (0 is the paper's rule).
    """
    dx, dy = _difference(waypoint_xy, reference_xy)
    along_m = math.cos(lane_yaw_rad) * dx + math.sin(lane_yaw_rad) * dy
    return along_m < lookahead_m


def advance_index(
    reference_xy: FloatArray,
    waypoints_g: FloatArray,
    lane_yaw_rad: FloatArray,
    index: int,
    *,
    lookahead_m: float,
) -> int:
    """Algorithm 1's i <- i + 1 loop: skip every waypoint the reference point has passed.

    The last waypoint is only left behind by the paper's own rule (lookahead 0),
    so the controller keeps steering at it while the speed profile stops there.
    Returns ``len(waypoints_g)`` once every waypoint has been used.
    """
    count = len(waypoints_g)
    while index < count:
        ahead = lookahead_m if index < count - 1 else 0.0
        if not waypoint_passed(reference_xy, waypoints_g[index], float(lane_yaw_rad[index]), ahead):
            break
        index += 1
    return index


def lookahead_index(
    reference_xy: FloatArray,
    waypoints_g: FloatArray,
    lane_yaw_rad: FloatArray,
    index: int,
    *,
    lookahead_m: float,
) -> int:
    """The first waypoint from ``index`` on at least ``lookahead_m`` ahead ALONG THE PATH.

    The distance to waypoint j >= i (i = ``index``, not yet passed) is
    (p_i - x) . t_i + sum_{k=i}^{j-1} |p_{k+1} - p_k|: the reference's distance to p_i's
    perpendicular line plus the chords beyond. Measuring it along p_j's own tangent
    instead, (p_j - x) . t_j, is the same on a straight lane but R sin(s / R) on an
    arc of radius R: below R = lookahead no waypoint of a 90 degree arc is ever that
    far ahead, and the target jumps to the arc's exit (the chair cuts the arc). The
    last waypoint is the target at the latest.
    """
    count = len(waypoints_g)
    if index >= count - 1 or lookahead_m <= 0.0:
        return advance_index(reference_xy, waypoints_g, lane_yaw_rad, index, lookahead_m=0.0)
    dx, dy = _difference(waypoints_g[index], reference_xy)
    yaw = float(lane_yaw_rad[index])
    along = math.cos(yaw) * dx + math.sin(yaw) * dy
    j = index
    while j < count - 1 and along < lookahead_m:
        ax, ay = _difference(waypoints_g[j + 1], waypoints_g[j])
        along += math.hypot(ax, ay)
        j += 1
    return j


def first_unpassed_index(
    reference_xy: FloatArray, waypoints_g: FloatArray, lane_yaw_rad: FloatArray
) -> int:
    """Where a fresh waypoint list starts (Algorithm 1 resets i to its first point)."""
    return advance_index(reference_xy, waypoints_g, lane_yaw_rad, 0, lookahead_m=0.0)
