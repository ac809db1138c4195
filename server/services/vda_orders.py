"""The VDA 5050 bridge's memory of the last order sent to each vehicle (``vda_orders``).

VDA 5050 vehicles report progress only in their state, against the order the
master control sent; a bridge that starts without that order could not tell what
the vehicle's states mean. This keeps it in the database
(``server.link.mqtt_bridge.OrderMemory``), written at every send.
"""

from __future__ import annotations

from protocol.agent_link import Order
from server.db.models import VdaOrderRow, utcnow
from server.db.session import Database


class DbOrderMemory:
    def __init__(self, db: Database) -> None:
        self.db = db

    async def remember(self, robot_id: str, order: Order) -> None:
        async with self.db.write() as session:
            row = await session.get(VdaOrderRow, robot_id)
            if row is None:
                row = VdaOrderRow(robot_id=robot_id)
                session.add(row)
            row.order_id = order.order_id
            row.order_json = order.model_dump_json()
            row.sent_at = utcnow()

    async def recall(self, robot_id: str) -> Order | None:
        async with self.db.read() as session:
            row = await session.get(VdaOrderRow, robot_id)
        return None if row is None else Order.model_validate_json(row.order_json)
