"""Agent links across replicas: the robot's link may be held by another process.

``ClusterLinks`` is what the services hold as ``Fleet.link`` when replicas share a
PostgreSQL database: a robot linked here is sent to directly (``AgentLinks``), one
linked to another live replica through the database (``link_outbox`` and a
NOTIFY: the replica that holds the link sends it). ``PresenceListener`` sits
between a transport and the dispatcher's listener and records in ``agent_links``
which replica holds each robot's link.
"""

from __future__ import annotations

from typing import Any

from protocol.agent_link import Event, Hello, InstantAction, Order, State, Telemetry
from server.cluster.replica import Replica
from server.link.connection import ConnectionState
from server.link.errors import AgentNotConnected
from server.link.listener import AgentListener
from server.link.transports import AgentLinks


class ClusterLinks:
    def __init__(self, local: AgentLinks, replica: Replica) -> None:
        self.local = local
        self.replica = replica

    def transport_of(self, robot_id: str) -> str | None:
        """``"websocket"`` or ``"mqtt"`` here, ``"replica"`` (another one holds it), None."""
        here = self.local.transport_of(robot_id)
        if here is not None:
            return here
        return "replica" if robot_id in self.replica.remote else None

    def is_connected(self, robot_id: str) -> bool:
        return self.transport_of(robot_id) is not None

    def connected_robots(self) -> list[str]:
        return sorted({*self.local.connected_robots(), *self.replica.remote})

    def connection_state(self, robot_id: str) -> ConnectionState:
        if robot_id in self.replica.remote and not self.local.is_connected(robot_id):
            return "online"
        return self.local.connection_state(robot_id)

    async def send_order(self, robot_id: str, order: Any) -> None:
        if self.local.is_connected(robot_id):
            await self.local.send_order(robot_id, order)
            return
        await self._relay(robot_id, "order", order)

    async def send_instant_action(self, robot_id: str, action: Any) -> None:
        if self.local.is_connected(robot_id):
            await self.local.send_instant_action(robot_id, action)
            return
        await self._relay(robot_id, "action", action)

    async def _relay(self, robot_id: str, kind: str, message: Order | InstantAction) -> None:
        replica = self.replica.remote.get(robot_id)
        if replica is None:
            raise AgentNotConnected(robot_id)
        try:
            await self.replica.send(robot_id, replica, kind, message.model_dump_json())
        except ConnectionError as exc:
            raise AgentNotConnected(robot_id) from exc

    async def deliver(self, robot_id: str, kind: str, body: str) -> bool:
        """Send what another replica decided to a robot linked here; False if it is gone."""
        if not self.local.is_connected(robot_id):
            return False
        try:
            if kind == "order":
                await self.local.send_order(robot_id, Order.model_validate_json(body))
            else:
                await self.local.send_instant_action(
                    robot_id, InstantAction.model_validate_json(body)
                )
        except AgentNotConnected:
            return False
        return True


class PresenceListener:
    """An ``AgentListener`` that first records the link's replica, then passes frames on.

    A link that closes here after the robot linked to another replica is not a
    robot going silent: its ``on_disconnect`` stops here.
    """

    def __init__(self, inner: AgentListener, replica: Replica, *, transport: str) -> None:
        self.inner = inner
        self.replica = replica
        self.transport = transport

    def __getattr__(self, name: str) -> Any:  # the listener's other attributes (on_position)
        return getattr(self.inner, name)

    async def on_connect(self, robot_id: str, hello: Hello) -> None:
        await self.replica.link_up(robot_id, self.transport)
        await self.inner.on_connect(robot_id, hello)

    async def on_disconnect(self, robot_id: str) -> None:
        if await self.replica.link_down(robot_id):
            await self.inner.on_disconnect(robot_id)

    async def on_state(self, robot_id: str, state: State) -> None:
        await self.inner.on_state(robot_id, state)

    async def on_event(self, robot_id: str, event: Event) -> None:
        await self.inner.on_event(robot_id, event)

    async def on_telemetry(self, robot_id: str, telemetry: Telemetry) -> None:
        await self.inner.on_telemetry(robot_id, telemetry)
