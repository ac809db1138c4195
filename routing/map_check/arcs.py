"""Rule ``arc-radius``: taped arcs the agent cannot follow, or is not proven to.

An arc of radius r has curvature 1 / r over its whole length. Below
``arc_radius_floor_m`` (issue 13's goal for the agent, 0.4 m) it is an error;
from there up to ``proven_arc_radius_m`` a warning: the agent may lose the tape
there. By default the two are the same, 0.4 m: the tape courses' arc-40cm is
followed towing and standalone (the camera 0.9 m ahead of the chair axle looks
past such an arc; the map prior carries the path through it).
"""

from __future__ import annotations

from protocol.hospital_map import HospitalMap
from routing.map_check.problems import CheckLimits, Problem, Where


def arc_problems(hospital: HospitalMap, limits: CheckLimits) -> list[Problem]:
    out = []
    for lane in hospital.lanes:
        for i, v in enumerate(lane.path):
            r = v.arc_radius_m
            if r is None or r >= max(limits.proven_arc_radius_m, limits.arc_radius_floor_m):
                continue
            where = Where(lanes=(lane.id,), point=(v.x, v.y))
            if r < limits.arc_radius_floor_m:
                message = (
                    f"{_corner(lane.id, i, v.x, v.y)} is rounded with radius {r:.2f} m, tighter "
                    f"than {limits.arc_radius_floor_m:.2f} m, the tightest arc the agent is meant "
                    "to follow; widen the arc"
                )
                out.append(Problem("arc-radius", "error", where, message))
            else:
                message = (
                    f"{_corner(lane.id, i, v.x, v.y)} is rounded with radius {r:.2f} m, tighter "
                    f"than {limits.proven_arc_radius_m:.2f} m, the tightest arc the agent is proven "
                    "to follow today; it may lose the tape there"
                )
                out.append(Problem("arc-radius", "warning", where, message))
    return out


def _corner(lane_id: str, i: int, x: float, y: float) -> str:
    return f"lane {lane_id!r} path[{i}] at ({x:.2f}, {y:.2f})"
