"""Transfers inside a run: where the robot changes lanes, and the towed chair's pivot there.

A transfer node often sits where the old tape turns a corner to join the bundle
the new tape runs in (the route leaves the old lane at its corner vertex). Per
transfer after edge k the plan says:

- where to stop: on the node, or ``TRANSFER_OVERRUN_M`` past it along the old
  tape when that tape goes on in the new lane's direction (both run side by
  side there, so the robot changes colour without stopping in a corner's arc);
- whether the new lane turns away (a towed chair must pivot on the node first);
- whether the old tape turns a corner on the node (the followed path then ends
  on the node instead of being rounded off by a virtual arc).

The pivot turns the chair on the spot about its main axle: c_w = (0, omega_w), with
omega_w on a jerk-limited profile over the heading still to turn (the speed plan's
S-curve, ``control/speed_profile.SpeedPlanner``, in radians): up to
``PIVOT_RATE_RADPS``, its rate of change within ``PIVOT_ACCEL_RADPS2`` and that
acceleration's own rate within ``PIVOT_JERK_RADPS3``. The seat, a distance r ahead
of the axle, then feels the jerk of a point on a turning body,

    |j| = r sqrt((alpha' - omega^3)^2 + 9 omega^2 alpha^2)

which a step in alpha (a rate-limited omega, alpha' unbounded) makes as large as the
motors allow: the seat of a bariatric chair (r = 0.24 m) felt 1.3 m/s^3 as the pivot
levelled off. With alpha' <= 1 rad/s^3 it stays under 0.25 m/s^3.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from protocol.agent_link import Order
from protocol.geometry import FloatArray, wrap_angle
from protocol.hospital_map import HospitalMap
from robot_agent.control.speed_profile import SpeedConstraint, SpeedPlanner
from robot_agent.mission.edge_path import EdgePath, joined, lane_beyond

PIVOT_RATE_RADPS = 0.3  # [rad/s] a towed chair turning on the spot
PIVOT_ACCEL_RADPS2 = 0.3  # [rad/s^2]
PIVOT_JERK_RADPS3 = 1.0  # [rad/s^3] the seat, 0.24 m from the axle at most, feels 0.25 m/s^3
PIVOT_TOLERANCE_RAD = math.radians(2.0)  # a heading this close needs no pivot
PIVOT_STOP_TOLERANCE_RAD = math.radians(0.2)  # the S-curve's stop counts as reached this close
PIVOT_BRAKE_FRACTION = 0.8  # of PIVOT_ACCEL_RADPS2, the plateau a planned stop starts with
TRANSFER_OVERRUN_M = 1.2  # [m] follow the old tape this far past a corner transfer
CORNER_TURN_RAD = math.radians(30.0)  # the old tape turning this much at a node is a corner


def turns_at_node(path: EdgePath, beyond: FloatArray) -> bool:
    """The old tape turns a corner (over CORNER_TURN_RAD) right after the edge's end."""
    if len(beyond) == 0:
        return False
    end = path.points[-1]
    far = beyond[np.linalg.norm(beyond - end, axis=1) >= 0.1]
    if len(far) == 0:
        return False
    d = far[0] - end
    turn = wrap_angle(math.atan2(float(d[1]), float(d[0])) - path.heading_at(path.length_m))
    return abs(turn) > CORNER_TURN_RAD


@dataclass
class TransferPlan:
    """The run's transfers, by the index of the edge they end."""

    stops: dict[int, tuple[float, float]] = field(default_factory=dict)
    turning: set[int] = field(default_factory=set)  # the new lane leaves the old at an angle
    corners: set[int] = field(default_factory=set)  # ... where the old tape turns a corner

    def plan(self, order: Order, k: int, path: EdgePath, hospital: HospitalMap) -> EdgePath:
        """Plan the transfer after edge ``k`` (followed along ``path``); returns the path
        to follow on edge ``k``: ``path``, or it continued past the node (overrun)."""
        edge, nxt = order.edges[k], order.edges[k + 1]
        node = order.nodes[k + 1]
        self.stops[k] = (node.position.x_m, node.position.y_m)
        try:
            lane = hospital.lane(edge.lane_id)
        except KeyError:
            return path
        beyond = lane_beyond(
            lane.centreline, edge.end_s_m, edge.direction, TRANSFER_OVERRUN_M + 0.3
        )
        next_path = EdgePath.of(nxt, node, order.nodes[k + 2])
        if len(beyond) >= 2 and next_path.length_m > TRANSFER_OVERRUN_M + 0.2:
            extended = joined(path, beyond)
            s_over = path.length_m + TRANSFER_OVERRUN_M
            here = extended.point_at(s_over)
            there = next_path.point_at(TRANSFER_OVERRUN_M)
            turn = wrap_angle(
                extended.heading_at(s_over) - next_path.heading_at(TRANSFER_OVERRUN_M)
            )
            if math.dist(here, there) < 0.3 and abs(turn) < math.radians(20.0):
                self.stops[k] = here
                return extended
        self.turning.add(k)
        if turns_at_node(path, beyond):
            self.corners.add(k)
        return path


class Pivot:
    """omega_w for a towed chair turning on the spot: a jerk-limited S-curve onto the
    heading (module docstring), re-planned every step from the measured error."""

    def __init__(self) -> None:
        self.omega_radps = 0.0
        self.alpha_radps2 = 0.0
        self._sign = 0.0  # the way this pivot turns; 0: none under way
        self._planner = SpeedPlanner(
            accel_max_mps2=PIVOT_ACCEL_RADPS2,
            jerk_max_mps3=PIVOT_JERK_RADPS3,
            brake_plan_fraction=PIVOT_BRAKE_FRACTION,
            stop_tolerance_m=PIVOT_STOP_TOLERANCE_RAD,
        )

    def turning(self, error_rad: float) -> float:
        """The way the pivot turns (+1 counter-clockwise, -1, 0: none needed)."""
        if self._sign != 0.0:
            return self._sign
        return 0.0 if abs(error_rad) < PIVOT_TOLERANCE_RAD else math.copysign(1.0, error_rad)

    def step(self, error_rad: float, dt_s: float, free_rad: float | None = None) -> float | None:
        """The next omega_w toward a heading ``error_rad`` away; None once the turn has
        come to rest within ``PIVOT_TOLERANCE_RAD`` (omega reset). ``free_rad``: the
        protective field's room (``pivot_guard``): the turn stops short of it, and
        holds there (0.0) until it grows."""
        if self._sign == 0.0:
            if abs(error_rad) < PIVOT_TOLERANCE_RAD:
                return None
            self._sign = 1.0 if error_rad > 0.0 else -1.0
            self._planner.reset()
        left = self._sign * error_rad  # still to turn the way the pivot turns
        constraints = [SpeedConstraint(max(left, 0.0), 0.0)]
        held = free_rad is not None and free_rad < left
        if free_rad is not None:
            constraints.append(SpeedConstraint(max(free_rad, 0.0), 0.0))
        step = self._planner.step(constraints, PIVOT_RATE_RADPS, dt_s)
        self.omega_radps = self._sign * step.speed_mps
        self.alpha_radps2 = self._sign * step.accel_mps2
        if held and step.speed_mps <= 0.0 and step.accel_mps2 == 0.0:
            return 0.0  # held short of something in the way, the turn not done
        if step.speed_mps <= 0.0 and step.accel_mps2 == 0.0:
            # at rest: done, or (the heading estimate moved) a new pivot from here
            self.omega_radps = self._sign = 0.0
            return None if abs(error_rad) < PIVOT_TOLERANCE_RAD else self.step(error_rad, dt_s)
        return self.omega_radps
