"""The VDA 5050 bridge's memory of each vehicle's last order, on SQLite and PostgreSQL."""

from __future__ import annotations

from server_kit import DatabaseTarget

from protocol.agent_link import NodePosition, Order, OrderNode
from server.services.vda_orders import DbOrderMemory


def _order(order_id: str, station: str) -> Order:
    node = OrderNode(node_id="n0", sequence_id=0, kind="station", station=station,
                     position=NodePosition(x_m=1.0, y_m=2.0, yaw_rad=0.0, lane_id="red", s_m=1.0))  # fmt: skip
    return Order(order_id=order_id, nodes=[node])


async def test_the_last_order_sent_is_recalled_whole_and_a_new_one_replaces_it(
    database: DatabaseTarget,
) -> None:
    db = database.database()
    try:
        await db.migrate()
        memory = DbOrderMemory(db)
        assert await memory.recall("vv-1") is None
        ride, home = _order("ride-3-c", "Ward A"), _order("home-2-b", "Depot")
        await memory.remember("vv-1", _order("ride-1-a", "Lobby"))
        await memory.remember("vv-2", home)
        await memory.remember("vv-1", ride)
        assert await memory.recall("vv-1") == ride  # every field, its timestamp too
        assert await memory.recall("vv-2") == home
    finally:
        await db.dispose()
