"""The flank rangers: ultrasonic sensors on the robot's sides, for the towed pivot.

The forward depth camera never sees where a towed pivot swings the robot: it moves
sideways round the chair's axle. Each ranger (``protocol.robot.RangerSpec``) reports
the nearest echo in its beam: the range along ``RAYS`` rays spread over the beam to
the footprints on the floor (robots, chairs, people, beds and carts: what the shared
floor holds), the nearest of them, with the sensor's errors: Gaussian noise growing
with range, no echo now and then (``dropout_prob``: inf), inf beyond the maximum
range, and the minimum range for anything closer (the near field rings). The
robot's own body and the chair it carries or is sent to (its footprints' ``owner``)
are masked, as a driver masks what its mounting always sees. A reading is made
when it is due (``rate_hz``) and kept until the next one.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence

import numpy as np

from protocol.robot import RangerSpec
from robot_agent.hardware import RangerReading
from sim.footprints import Footprint
from sim.robot_body import Pose

RAYS = 9  # rays across each beam


def ray_range_m(x: float, y: float, bearing: float, body: Footprint) -> float:
    """Distance along the ray from (x, y) at ``bearing`` (in G) to ``body`` (inf: misses)."""
    ux, uy = math.cos(bearing), math.sin(bearing)
    dx, dy = body.x_m - x, body.y_m - y
    if body.is_circle:
        along = ux * dx + uy * dy
        disc = along * along - (dx * dx + dy * dy) + body.radius_m**2
        if disc < 0.0:
            return math.inf
        root = math.sqrt(disc)
        t = along - root if along - root > 0.0 else along + root
        return t if t > 0.0 else math.inf
    # the slab method in the box's frame
    c, s = math.cos(body.yaw_rad), math.sin(body.yaw_rad)
    ox, oy = -(c * dx + s * dy), -(-s * dx + c * dy)
    bx, by = c * ux + s * uy, -s * ux + c * uy
    enter, leave = -math.inf, math.inf
    for o, u, h in ((ox, bx, body.half_x_m), (oy, by, body.half_y_m)):
        if abs(u) < 1e-12:
            if abs(o) > h:
                return math.inf
            continue
        t1, t2 = (-h - o) / u, (h - o) / u
        enter, leave = max(enter, min(t1, t2)), min(leave, max(t1, t2))
    if enter > leave or leave <= 0.0:
        return math.inf
    return max(enter, 0.0)


class Rangers:
    """One robot's flank rangers (see the module docstring)."""

    def __init__(self, specs: Sequence[RangerSpec], *, seed: int) -> None:
        self.specs = tuple(specs)
        self._rng = np.random.default_rng(seed)
        self._reading = RangerReading(tuple(math.inf for _ in self.specs), -math.inf, 0)
        self._due_s = -math.inf

    def read(
        self, t_s: float, pose: Pose, owner: str, bodies: Callable[[], list[Footprint]]
    ) -> RangerReading:
        """The newest reading at ``t_s`` of a robot at ``pose`` (in G)."""
        if t_s < self._due_s or not self.specs:
            return self._reading
        rate = min(spec.rate_hz for spec in self.specs)
        self._due_s = t_s + 1.0 / rate
        x, y, yaw = pose
        c, s = math.cos(yaw), math.sin(yaw)
        others = [b for b in bodies() if b.owner != owner]
        ranges = []
        for spec in self.specs:
            sx, sy = (
                x + c * spec.mount_x_m - s * spec.mount_y_m,
                y + s * spec.mount_x_m + c * spec.mount_y_m,
            )
            true = self.true_range_m(spec, sx, sy, yaw + spec.yaw_rad, others)
            ranges.append(self._measure(spec, true))
        self._reading = RangerReading(tuple(ranges), t_s, self._reading.seq + 1)
        return self._reading

    @staticmethod
    def true_range_m(
        spec: RangerSpec, x: float, y: float, axis: float, bodies: Sequence[Footprint]
    ) -> float:
        """The nearest body within the beam from (x, y) looking along ``axis`` (in G)."""
        reach = spec.max_range_m
        near = [b for b in bodies if math.hypot(b.x_m - x, b.y_m - y) - b.bound_m <= reach]
        best = math.inf
        for k in range(RAYS):
            bearing = axis + spec.beam_half_angle_rad * (2.0 * k / (RAYS - 1) - 1.0)
            for body in near:
                best = min(best, ray_range_m(x, y, bearing, body))
        return best

    def _measure(self, spec: RangerSpec, true: float) -> float:
        if true > spec.max_range_m or self._rng.random() < spec.dropout_prob:
            return math.inf
        noisy = true + self._rng.normal(0.0, spec.sigma_m + spec.sigma_per_m * true)
        return float(min(max(noisy, spec.min_range_m), spec.max_range_m))
