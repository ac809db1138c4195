"""What ``RobotAgent`` needs of its link to the dispatcher, whichever transport carries it.

``robot_agent.link_client.AgentLinkClient`` (TowFleet's WebSocket agent link) and
``robot_agent.vda5050_client.VdaLinkClient`` (VDA 5050 over MQTT) both provide it.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol

from protocol.agent_link import EventKind, ObstacleKind, Point, Pose, Telemetry
from robot_agent.link_client import LinkHandler


class AgentTransport(Protocol):
    @property
    def connected(self) -> bool: ...

    async def run(self) -> None: ...

    async def close(self) -> None: ...

    async def wait_connected(self, timeout_s: float) -> None: ...

    async def send_event(
        self,
        kind: EventKind,
        *,
        order_id: str | None = None,
        node_id: str | None = None,
        station: str | None = None,
        reason: str | None = None,
        pose: Pose | None = None,
        tag_id: int | None = None,
        obstacle: ObstacleKind | None = None,
        blocked_for_s: float | None = None,
        obstacle_at: Point | None = None,
    ) -> Any: ...

    async def send_telemetry(self, telemetry: Telemetry) -> bool: ...


TransportFactory = Callable[[LinkHandler], AgentTransport]
