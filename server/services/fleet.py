"""The fleet as the services see it: link connectivity plus each robot's live report."""

from __future__ import annotations

from typing import Any, Protocol

from server.db.models import Robot
from server.schemas import RobotPublic
from server.services.views import LiveRobot, robot_public


class AgentLink(Protocol):
    """What the dispatcher needs of ``server.link.hub.LinkHub``."""

    async def send_order(self, robot_id: str, order: Any) -> None: ...

    async def send_instant_action(self, robot_id: str, action: Any) -> None: ...

    def is_connected(self, robot_id: str) -> bool: ...


class Fleet:
    def __init__(self, link: AgentLink | None = None) -> None:
        self.link = link
        self.live: dict[str, LiveRobot] = {}

    def connected(self, robot_id: str) -> bool:
        return self.link is not None and self.link.is_connected(robot_id)

    def live_of(self, robot_id: str) -> LiveRobot:
        live = self.live.get(robot_id)
        if live is None:
            live = self.live[robot_id] = LiveRobot(robot_id)
        return live

    def view(self, robot: Robot) -> RobotPublic:
        return robot_public(robot, self.live.get(robot.id), connected=self.connected(robot.id))

    def pose_of(self, robot: Robot) -> tuple[float, float, float] | None:
        live = self.live.get(robot.id)
        if live is not None and live.pose is not None:
            return live.pose
        if robot.pose_x_m is None or robot.pose_y_m is None:
            return None
        return (robot.pose_x_m, robot.pose_y_m, robot.pose_yaw_rad or 0.0)

    def soc_of(self, robot: Robot) -> float | None:
        live = self.live.get(robot.id)
        if live is not None and live.battery_soc is not None:
            return live.battery_soc
        return robot.battery_soc
