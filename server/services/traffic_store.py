"""Traffic reservations in the database: ``traffic_plans`` and ``traffic_holds``.

Written before the order that relies on them is sent; read back when the
dispatcher starts (``server.services.traffic.TrafficService.restore``).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from sqlalchemy import delete, select

from protocol.agent_link import Order
from routing.traffic.allocation import TrafficTable
from server.db.models import TrafficHold, TrafficPlan
from server.db.session import Database


@dataclass(frozen=True)
class StoredPlan:
    robot_id: str
    order: Order
    released_edges: int
    urgent: bool


async def save_traffic(
    db: Database, table: TrafficTable, orders: dict[str, Order], robot_ids: Sequence[str]
) -> None:
    """Replace the stored plan and holds of each of ``robot_ids`` with the table's."""
    async with db.write() as session:
        for robot_id in robot_ids:
            await session.execute(delete(TrafficHold).where(TrafficHold.robot_id == robot_id))
            await session.execute(delete(TrafficPlan).where(TrafficPlan.robot_id == robot_id))
            for resource, direction in table.holds.get(robot_id, {}).items():
                session.add(TrafficHold(robot_id=robot_id, resource=resource, direction=direction))
            order, plan = orders.get(robot_id), table.plans.get(robot_id)
            if order is not None and plan is not None:
                session.add(
                    TrafficPlan(
                        robot_id=robot_id,
                        order_id=order.order_id,
                        order_update_id=order.order_update_id,
                        released_edges=plan.released_edges,
                        urgent=int(plan.urgent),
                        order_json=order.model_dump_json(),
                    )
                )


async def load_traffic(db: Database) -> tuple[list[StoredPlan], list[tuple[str, str, int]]]:
    """The stored plans, and the holds as (robot, resource, direction)."""
    async with db.read() as session:
        plans = (await session.scalars(select(TrafficPlan))).all()
        holds = (await session.scalars(select(TrafficHold))).all()
    return (
        [
            StoredPlan(
                p.robot_id,
                Order.model_validate_json(p.order_json),
                p.released_edges,
                bool(p.urgent),
            )
            for p in plans
        ],
        [(h.robot_id, h.resource, h.direction) for h in holds],
    )
