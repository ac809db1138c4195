"""What the traffic manager shows: reservations, waits, blocked resources, deadlocks.

``GET /api/v1/traffic`` and the dashboard's overlay read this snapshot of the
``TrafficTable`` (``server.services.traffic``).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field

from routing.traffic.allocation import TrafficTable
from routing.traffic.resources import ResourceMap


@dataclass
class TrafficFigures:
    waits_s: list[float] = field(default_factory=list)  # [s] each finished wait, wall clock
    detected: int = 0  # deadlocks
    resolved: int = 0
    unresolved: int = 0


def traffic_snapshot(
    table: TrafficTable,
    resources: ResourceMap,
    figures: TrafficFigures,
    *,
    waiting_since: dict[str, float],
) -> dict[str, object]:
    now = time.monotonic()
    return {
        "reservations": [
            {
                "robot_id": h.robot_id,
                "resource": h.resource,
                "direction": h.direction,
                "kind": resources.resources[h.resource].kind,
                "outline": [list(p) for p in resources.resources[h.resource].outline],
            }
            for h in table.all_holds()
        ],
        "waits": [
            {
                "robot_id": rid,
                "resource": w.resource,
                "blocked_by": list(w.by),
                "reason": w.reason,
                "waiting_s": round(now - waiting_since.get(rid, now), 1),
            }
            for rid, w in sorted(table.waits.items())
        ],
        "blocked": [{"resource": r, "what": what} for r, what in sorted(table.blocked.items())],
        "deadlocks": {
            "detected": figures.detected,
            "resolved": figures.resolved,
            "unresolved": figures.unresolved,
        },
        "waits_completed": len(figures.waits_s),
        "wait_mean_s": _mean(figures.waits_s),
        "wait_p95_s": _p95(figures.waits_s),
    }


def _mean(values: list[float]) -> float:
    return round(sum(values) / len(values), 2) if values else 0.0


def _p95(values: list[float]) -> float:
    if not values:
        return 0.0
    ordered = sorted(values)
    return round(ordered[min(len(ordered) - 1, math.ceil(0.95 * len(ordered)) - 1)], 2)
