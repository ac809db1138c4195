"""Confirming the nodes a run reaches on the floor's fiducials (reporting only).

A node (a transfer on the way, or the node where a run stops) counts as
confirmed when a tag whose map position lies within ``node_confirm_radius_m``
of the node's position gave an ACCEPTED fix since the robot set off along the
edge that ends there; the nearest such tag names the confirmation. A rejected
fix never confirms (that tag was moved or misread). Unconfirmed means no tag
near the node was seen on the approach (missing, dirty, occluded): the robot
reached it on the pose sensor's dead reckoning since the last fix, and the ride
goes on exactly as before. Nothing here steers; the stop point does not move.
"""

from __future__ import annotations

import logging
from collections import deque
from dataclasses import dataclass

from protocol.agent_link import OrderNode
from robot_agent.mission.localization import Localization

log = logging.getLogger("towfleet.agent.mission")

MAX_CHECKS = 1000  # the latest node checks kept for reports (an agent runs for months)


@dataclass(frozen=True, slots=True)
class NodeCheck:
    """One node reached, and the floor tag that confirmed it (None: dead reckoning)."""

    node_id: str
    kind: str  # the order node's kind: start, transfer or station
    t_s: float  # when it was reached, on the robot's clock
    tag_id: int | None

    @property
    def confirmed(self) -> bool:
        return self.tag_id is not None


class NodeConfirmer:
    """Judges each node a run reaches against the localisation's accepted tag fixes."""

    def __init__(self, localization: Localization, *, radius_m: float) -> None:
        self._loc = localization
        self._radius_m = radius_m
        self.checks: deque[NodeCheck] = deque(maxlen=MAX_CHECKS)

    def reached(self, node: OrderNode, *, since_s: float, t_s: float) -> NodeCheck:
        """``node`` reached at ``t_s``; its approach began at ``since_s`` (the edge's start)."""
        xy = (node.position.x_m, node.position.y_m)
        tag_id = self._loc.seen_near(xy, radius_m=self._radius_m, since_s=since_s)
        check = NodeCheck(node.node_id, node.kind, t_s, tag_id)
        self.checks.append(check)
        if tag_id is None:
            log.info("reached %s %s: no tag seen within %.1f m, dead reckoning",
                     node.kind, node.station or node.node_id, self._radius_m)  # fmt: skip
        else:
            log.info("reached %s %s: confirmed by tag %d",
                     node.kind, node.station or node.node_id, tag_id)  # fmt: skip
        return check
