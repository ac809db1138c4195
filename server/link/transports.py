"""Both agent transports behind one face: the WebSocket hub and the VDA 5050 bridge.

The services hold one ``AgentLinks`` (``Fleet.link``) and never ask which way a robot
is linked: an order goes out on whichever transport the robot is on now.
"""

from __future__ import annotations

from typing import Any

from server.link.connection import ConnectionState
from server.link.errors import AgentNotConnected
from server.link.hub import LinkHub
from server.link.mqtt_bridge import MqttBridge


class AgentLinks:
    def __init__(self, hub: LinkHub, bridge: MqttBridge | None = None) -> None:
        self.hub = hub
        self.bridge = bridge

    def _transport(self, robot_id: str) -> LinkHub | MqttBridge:
        if self.hub.is_connected(robot_id):
            return self.hub
        if self.bridge is not None and self.bridge.is_connected(robot_id):
            return self.bridge
        raise AgentNotConnected(robot_id)

    def transport_of(self, robot_id: str) -> str | None:
        """``"websocket"``, ``"mqtt"`` or None (not linked)."""
        if self.hub.is_connected(robot_id):
            return "websocket"
        if self.bridge is not None and self.bridge.is_connected(robot_id):
            return "mqtt"
        return None

    def is_connected(self, robot_id: str) -> bool:
        return self.transport_of(robot_id) is not None

    def connected_robots(self) -> list[str]:
        mqtt = self.bridge.connected_robots() if self.bridge is not None else []
        return sorted({*self.hub.connected_robots(), *mqtt})

    def connection_state(self, robot_id: str) -> ConnectionState:
        if self.hub.is_connected(robot_id) or self.bridge is None:
            return self.hub.connection_state(robot_id)
        return self.bridge.connection_state(robot_id)

    async def send_order(self, robot_id: str, order: Any) -> None:
        await self._transport(robot_id).send_order(robot_id, order)

    async def send_instant_action(self, robot_id: str, action: Any) -> None:
        await self._transport(robot_id).send_instant_action(robot_id, action)
