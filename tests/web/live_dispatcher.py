"""The real dispatcher for the dashboard's tests: ``server.app`` under uvicorn on
loopback, SQLite in a tmp folder, real tokens and people's accounts (``ACCOUNTS``),
and parked agents on the real link.

``stop()`` then ``start()`` serves a fresh app on the same port and database,
which is what a dispatcher restart looks like to the dashboard.
"""

from __future__ import annotations

import asyncio
import contextlib
import socket
from collections.abc import AsyncIterator, Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import uvicorn

from cli.commands.serve import uvicorn_config
from protocol.agent_link import InstantAction, Order, OrderProgress, Pose, State, Telemetry
from protocol.hospital_map import HospitalMap
from robot_agent.link_client import AgentLinkClient, LinkClientSettings
from server.accounts import create_user
from server.app import create_app
from server.db.session import Database
from server.security import create_token
from server.settings import Settings


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


# username -> (role, password): the people who sign in on the dashboard in tests
ACCOUNTS: dict[str, tuple[str, str]] = {
    "alice": ("staff", "alice-pass-phrase"),
    "root": ("admin", "root-pass-phrase"),
}

FAST_LINK = LinkClientSettings(
    state_rate_hz=20.0, heartbeat_interval_s=0.2, backoff_initial_s=0.05, backoff_max_s=0.3
)


@dataclass
class ParkedAgent:
    """A robot that reports where it stands and records what it is told; it never drives."""

    robot_id: str
    x: float
    y: float
    yaw: float = 0.0
    mode: str = "idle"
    orders: list[Order] = field(default_factory=list)
    actions: list[str] = field(default_factory=list)

    def current_state(self) -> State:
        return State(
            robot_id=self.robot_id,
            pose=Pose(x_m=self.x, y_m=self.y, yaw_rad=self.yaw),
            mode=self.mode,  # type: ignore[arg-type]
            battery_soc=0.8,
            paused="pause" in self.actions[-1:],
            estopped="estop" in self.actions,
        )

    def current_progress(self) -> OrderProgress | None:
        return None

    async def on_order(self, order: Order) -> None:
        self.orders.append(order)

    async def on_instant_action(self, action: InstantAction) -> None:
        self.actions.append(action.action_type)


class LiveDispatcher:
    def __init__(
        self,
        tmp_path: Path,
        hospital: HospitalMap,
        *,
        agents: tuple[str, ...],
        port: int | None = None,
        settings: Callable[[dict[str, str]], dict[str, Any]] | None = None,
    ) -> None:
        self.hospital = hospital
        # extra settings, from the tokens made (a trusted proxy names one)
        self.settings = settings or (lambda _tokens: {})
        self.agent_ids = agents
        self.database_url = f"sqlite:///{tmp_path / 'towfleet.db'}"
        self.port = port or free_port()
        self.tokens: dict[str, str] = {}
        self.agents: dict[str, ParkedAgent] = {}
        self._links: list[tuple[AgentLinkClient, asyncio.Task[None]]] = []
        self._server: uvicorn.Server | None = None
        self._task: asyncio.Task[None] | None = None
        self.app: Any = None

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    async def make_tokens(self) -> None:
        db = Database(self.database_url)
        try:
            await db.migrate()
            async with db.write() as session:
                for role in ("admin", "staff", "viewer"):
                    self.tokens[role] = (await create_token(session, role=role))[1]
                for username, (role, password) in ACCOUNTS.items():
                    await create_user(session, username, role=role, password=password)
                for robot_id in self.agent_ids:
                    _, token = await create_token(session, role="agent", robot_id=robot_id)
                    self.tokens[robot_id] = token
        finally:
            await db.dispose()

    async def start(self) -> None:
        settings = Settings(
            database_url=self.database_url,
            heartbeat_timeout_s=1.0,
            assignment_interval_s=0.2,
            access_log=False,
            **self.settings(self.tokens),
        )
        self.app = create_app(settings, hospital=self.hospital)
        config = uvicorn_config(
            self.app, settings, host="127.0.0.1", port=self.port, log_level="warning",
            ws_ping_interval=None,
        )  # fmt: skip
        self._server = uvicorn.Server(config)
        self._task = asyncio.create_task(self._server.serve())
        while not self._server.started:
            if self._task.done():
                self._task.result()
            await asyncio.sleep(0.01)

    async def stop(self) -> None:
        assert self._server is not None and self._task is not None
        self._server.should_exit = True
        await asyncio.wait_for(self._task, 10.0)

    async def park(self, robot_id: str, x: float, y: float) -> ParkedAgent:
        """Connect a parked agent and wait until its link is up."""
        agent = ParkedAgent(robot_id, x, y)
        client = AgentLinkClient(
            self.url, robot_id, self.tokens[robot_id], agent, settings=FAST_LINK
        )
        self._links.append((client, asyncio.create_task(client.run())))
        self.agents[robot_id] = agent
        await client.wait_connected(5.0)
        return agent

    async def send_telemetry(self, robot_id: str, **fields: Any) -> None:
        client = next(c for c, _ in self._links if c.robot_id == robot_id)
        assert await client.send_telemetry(Telemetry(robot_id=robot_id, **fields))

    async def close(self) -> None:
        for client, task in self._links:
            await client.close()
            task.cancel()
            with contextlib.suppress(asyncio.CancelledError, Exception):
                await task
        if self._task is not None and not self._task.done():
            await self.stop()


@contextlib.asynccontextmanager
async def live_dispatcher(
    tmp_path: Path,
    hospital: HospitalMap,
    *,
    agents: tuple[str, ...] = (),
    port: int | None = None,
    settings: Callable[[dict[str, str]], dict[str, Any]] | None = None,
) -> AsyncIterator[LiveDispatcher]:
    live = LiveDispatcher(tmp_path, hospital, agents=agents, port=port, settings=settings)
    await live.make_tokens()
    await live.start()
    try:
        yield live
    finally:
        await live.close()
