"""``towfleet map check``: the drivability rules the agent depends on, beyond ``load_map``.

``load_map`` says whether a file is a map; this says whether robots can work on it.
Each rule returns problems that name the lane, station or point at fault
(docs/map-check.md lists the rules and their constants)::

    from routing.map_check import check_map
    report = check_map(hospital)
    report.errors, report.warnings       # [Problem(rule, severity, where, message), ...]

An error means a ride the dispatcher accepts would fail on the floor (it refuses
to start on such a map, ``require_drivable``); a warning means the agent is not
proven there, or the dispatcher will refuse some rides itself.
"""

from __future__ import annotations

from protocol.hospital_map import HospitalMap
from routing.errors import UndrivableMap
from routing.map_check.arcs import arc_problems
from routing.map_check.colours import hue_problems
from routing.map_check.docking import approach_problems
from routing.map_check.problems import RULES, CheckLimits, MapCheck, Problem, Rule, Where
from routing.map_check.reach import towing_problems, unreachable_problems
from routing.planner import RoutePlanner

__all__ = [
    "RULES",
    "CheckLimits",
    "MapCheck",
    "Problem",
    "Rule",
    "UndrivableMap",
    "Where",
    "check_map",
    "require_drivable",
]


def check_map(hospital: HospitalMap, *, limits: CheckLimits | None = None) -> MapCheck:
    """Every drivability problem of ``hospital``, in ``RULES`` order."""
    limits = limits if limits is not None else CheckLimits()
    planner = RoutePlanner(hospital)
    problems = unreachable_problems(hospital, planner)
    problems += towing_problems(hospital, planner, limits)
    problems += approach_problems(hospital, limits)
    problems += arc_problems(hospital, limits)
    problems += hue_problems(hospital, limits)
    return MapCheck(tuple(problems))


def require_drivable(
    hospital: HospitalMap, source: str, *, limits: CheckLimits | None = None
) -> MapCheck:
    """The check of ``hospital``; raises ``UndrivableMap`` listing the errors if it has any."""
    report = check_map(hospital, limits=limits)
    if report.errors:
        raise UndrivableMap(source, [str(p) for p in report.errors])
    return report
