"""Judging the agent's lane tracing against the simulator's ground truth.

``run_trace`` drives one robot along one lane with the agent's real stack
(``robot_agent.lane_follower``) and measures, on the simulator's side only, the
cross-track error to the true lane, the seat's accelerations, slip and faults.
"""

from harness.trace.course import CourseSpec, resolve_course
from harness.trace.metrics import TraceMetrics, corner_zones
from harness.trace.runner import TraceOptions, TraceResult, run_trace

__all__ = [
    "CourseSpec",
    "TraceMetrics",
    "TraceOptions",
    "TraceResult",
    "corner_zones",
    "resolve_course",
    "run_trace",
]
