"""Order updates as VDA 5050 sends them: from the last node of the previous base on.

The standard's order update carries the same ``orderId`` with a higher
``orderUpdateId``; its first node is the last released node (the base's end) of
the order the vehicle holds, with the same ``nodeId`` and ``sequenceId``, and it
leaves out what comes before that node (the vehicle still drives the part of the
old base it has not reached). The dispatcher sends updates that way
(``update_start``), and the vehicle puts the whole order back together
(``stitch_update``) before it plans or drives, so a TowFleet agent goes on from
where it is instead of starting the order over.
"""

from __future__ import annotations

from protocol.agent_link import Order
from protocol.vda5050.messages import Node, VdaOrder
from protocol.vda5050.orders import VdaOrderError


def base_end(order: VdaOrder) -> Node | None:
    """The last released node of ``order`` (where the vehicle must stop), if any."""
    base = [n for n in sorted(order.nodes, key=lambda n: n.sequenceId) if n.released]
    return base[-1] if base else None


def begins_at_base_end(current: VdaOrder, order: VdaOrder) -> bool:
    """``order``'s first node is ``current``'s base end (same nodeId and sequenceId)."""
    end = base_end(current)
    if end is None or not order.nodes:
        return False
    first = min(order.nodes, key=lambda n: n.sequenceId)
    return (first.nodeId, first.sequenceId) == (end.nodeId, end.sequenceId)


def stitch_update(current: VdaOrder, update: VdaOrder) -> VdaOrder:
    """The whole order that ``update`` of ``current`` makes.

    An update that begins at sequence 0 already is a whole order. Otherwise it must
    begin at ``current``'s base end; the nodes and edges of ``current`` before that
    node are kept, the node itself keeps its actions and gains the update's new ones
    (a master control may repeat them or leave them out), the rest comes from the update. Raises ``VdaOrderError`` (the
    standard's ``orderUpdateError``) naming both nodes when it does not stitch.
    """
    if not update.nodes:
        raise VdaOrderError(f"order {update.orderId} update {update.orderUpdateId}: no nodes")
    first = min(update.nodes, key=lambda n: n.sequenceId)
    if first.sequenceId == 0:
        return update
    if not begins_at_base_end(current, update):
        last = base_end(current)
        where = f"{last.nodeId!r} (sequenceId {last.sequenceId})" if last else "no released node"
        raise VdaOrderError(
            f"nodes[{first.nodeId}]: update {update.orderUpdateId} of order {update.orderId} "
            f"begins at sequenceId {first.sequenceId}, not at the base's last node {where}"
        )
    cut = first.sequenceId
    end = next(n for n in current.nodes if n.sequenceId == cut)
    held = {a.actionId for a in end.actions}  # the base's end keeps its own actions
    joined = end.model_copy(
        update={"actions": [*end.actions, *(a for a in first.actions if a.actionId not in held)]}
    )
    later = sorted((n for n in update.nodes if n.sequenceId > cut), key=lambda n: n.sequenceId)
    nodes = [n for n in current.nodes if n.sequenceId < cut] + [joined, *later]
    edges = [e for e in current.edges if e.sequenceId < cut] + sorted(
        update.edges, key=lambda e: e.sequenceId
    )
    return update.model_copy(update={"nodes": nodes, "edges": edges})


def update_start(previous: Order | None, order: Order) -> int:
    """The index of ``order``'s first node in the VDA message that carries it: 0 for a
    new order, else the last released node of the ``previous`` one sent (an update)."""
    if previous is None or previous.order_id != order.order_id:
        return 0
    if order.order_update_id <= previous.order_update_id:
        return 0  # a resend of the same update: whole, as the first time
    return max(0, previous.base_end)
