"""What a dispatcher replica does for the others (``server.cluster``, docs/deployment.md).

- ``record_lead``: taking the leader lock is written to the audit log (entity
  ``replica``), naming the replica it took over from.
- ``take_event``: another replica's event reaches this one's subscribers; a
  robot's live telemetry also updates this replica's view of it, so the leader
  assigns and sends home robots linked elsewhere from their latest pose and
  battery, not from the row persisted every few seconds.
- ``deliver``: an order or instant action the leader decided goes out on the
  link held here.
"""

from __future__ import annotations

import logging
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any

from sqlalchemy import select

from protocol.agent_link import Order
from server.cluster.links import ClusterLinks
from server.cluster.replica import Replica
from server.db.models import AuditEntry
from server.db.session import Database
from server.services.audit import DISPATCHER_ACTOR, record_transition
from server.services.dispatch_link import route_summary
from server.services.event_bus import EventBus
from server.services.fleet import Fleet
from server.services.metrics import Metrics
from server.services.unit_of_work import unit_of_work

log = logging.getLogger("towfleet.dispatcher")


@dataclass(frozen=True)
class Replication:
    db: Database
    bus: EventBus
    fleet: Fleet
    metrics: Metrics
    links: ClusterLinks

    async def record_lead(self, replica: Replica) -> None:
        """One audit row: this replica runs the fleet loops now, and after whom."""
        async with unit_of_work(self.db, self.bus) as unit:
            previous = await unit.session.scalar(
                select(AuditEntry.entity_id)
                .where(AuditEntry.entity == "replica", AuditEntry.to_status == "leader")
                .order_by(AuditEntry.id.desc())
                .limit(1)
            )
            me = str(replica.id)
            if previous is None:
                how = "the first leader on this database"
            elif previous == me:
                how = "again, its database connection back"
            else:
                how = f"taking over from replica {previous}, whose lock was released"
            record_transition(
                unit.session,
                entity="replica",
                entity_id=me,
                from_status="follower",
                to_status="leader",
                actor=DISPATCHER_ACTOR,
                reason=f"replica {me} ({replica.name}) runs the fleet loops, {how}",
            )

    def take_event(self, type_: str, data: dict[str, Any]) -> None:
        self.bus.deliver(type_, data)  # type: ignore[arg-type]  # typed by the other's bus
        robot_id = data.get("robot_id")
        if type_ != "robot.telemetry" or not isinstance(robot_id, str):
            return
        if self.links.local.is_connected(robot_id):
            return  # this replica's own report is newer
        live = self.fleet.live_of(robot_id)
        live.last_seen_at = datetime.now(UTC)
        pose = data.get("pose")
        if isinstance(pose, dict):
            live.pose = (float(pose["x"]), float(pose["y"]), float(pose["yaw_rad"]))
        for name in ("battery_soc", "mode", "speed_mps", "cross_track_m"):
            if name in data:
                setattr(live, name, data[name])

    async def deliver(self, robot_id: str, kind: str, body: str) -> None:
        if not await self.links.deliver(robot_id, kind, body):
            log.warning("robot %s: a %s from the leader found no link here", robot_id, kind)
            return
        if kind == "order":
            self.metrics.orders_sent.inc()
            self.fleet.live_of(robot_id).route = route_summary(Order.model_validate_json(body))
