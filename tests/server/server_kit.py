"""A real dispatcher for tests: the app under uvicorn on loopback, tokens, simulated agents.

Nothing here replaces production code: the app, database, link hub and agent
link client are the real ones; ``harness.scripted_robot.ScriptedRobot``, the fake
robot ``towfleet agent-link-client`` runs, plays the robot, node by node.
"""

from __future__ import annotations

import asyncio
import socket
from collections.abc import AsyncIterator, Callable
from contextlib import AbstractAsyncContextManager, asynccontextmanager
from dataclasses import dataclass, field
from typing import Any

import httpx
from raw_link import raw_agent
from websockets.asyncio.client import ClientConnection

from cli.commands.serve import DispatcherServer, uvicorn_config
from harness.scripted_robot import Script, ScriptedRobot
from protocol.agent_link import Pose
from protocol.hospital_map import HospitalMap
from robot_agent.link_client import AgentLinkClient, LinkClientSettings
from server.app import create_app
from server.db.session import Database
from server.security import create_token
from server.services.dispatcher import Dispatcher
from server.settings import Settings

FAST_CLIENT = LinkClientSettings(
    state_rate_hz=5.0, heartbeat_interval_s=0.2, backoff_initial_s=0.05, backoff_max_s=0.3
)


@dataclass(frozen=True)
class DatabaseTarget:
    url: str
    schema: str | None = None

    @property
    def dialect(self) -> str:
        return "postgresql" if self.url.startswith("postgres") else "sqlite"

    def database(self) -> Database:
        return Database(self.url, schema=self.schema)


def free_port() -> int:
    with socket.socket() as probe:
        probe.bind(("127.0.0.1", 0))
        return int(probe.getsockname()[1])


async def make_tokens(target: DatabaseTarget, agents: list[str]) -> dict[str, str]:
    """Migrate, then create admin, staff, viewer and one agent token per robot id."""
    db = target.database()
    try:
        await db.migrate()
        out = {}
        async with db.write() as session:
            for role in ("admin", "staff", "viewer"):
                out[role] = (await create_token(session, role=role))[1]
            for robot_id in agents:
                out[robot_id] = (await create_token(session, role="agent", robot_id=robot_id))[1]
        return out
    finally:
        await db.dispose()


@dataclass
class Kit:
    app: Any
    port: int
    tokens: dict[str, str]
    http: httpx.AsyncClient
    agents: dict[str, ScriptedRobot] = field(default_factory=dict)
    _tasks: list[tuple[AgentLinkClient, asyncio.Task[None]]] = field(default_factory=list)
    _robot_cache: dict[str, str] = field(default_factory=dict)

    @property
    def dispatcher(self) -> Dispatcher:
        return self.app.state.dispatcher  # type: ignore[no-any-return]

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    @property
    def ws_url(self) -> str:
        return f"ws://127.0.0.1:{self.port}"

    def raw_agent(self, robot_id: str) -> AbstractAsyncContextManager[ClientConnection]:
        """A hand-written agent's link (``raw_link.raw_agent``) with ``robot_id``'s token."""
        return raw_agent(self.ws_url, robot_id, self.tokens[robot_id])

    def auth(self, role: str = "staff") -> dict[str, str]:
        return {"Authorization": f"Bearer {self.tokens[role]}"}

    async def agent(
        self, robot_id: str, *, x: float, y: float, soc: float = 0.9, script: Script | None = None
    ) -> ScriptedRobot:
        """Start a simulated robot's agent and wait until its link is up and idle."""
        start = Pose(x_m=x, y_m=y, yaw_rad=0.0)
        agent = ScriptedRobot(robot_id, start, battery_soc=soc, script=script or Script())
        self.agents[robot_id] = agent
        await self.connect(agent)
        await self.until(lambda: self.robot_status(robot_id) == "idle" or agent.order is not None)
        return agent

    async def connect(self, agent: ScriptedRobot) -> None:
        """(Re)open ``agent``'s link with a new client, as a restarted agent process would."""
        client = AgentLinkClient(
            self.url, agent.robot_id, self.tokens[agent.robot_id], agent, settings=FAST_CLIENT
        )
        agent.client = client
        self._tasks.append((client, asyncio.create_task(client.run())))
        await client.wait_connected(5.0)

    async def stop_agent(self, robot_id: str) -> None:
        for client, task in list(self._tasks):
            if client.robot_id == robot_id:
                await client.close()
                await asyncio.wait_for(task, 3.0)
                self._tasks.remove((client, task))

    def robot_status(self, robot_id: str) -> str | None:
        """The status seen by the last ``refresh`` (``until`` refreshes before each check)."""
        return self._robot_cache.get(robot_id)

    async def until(self, predicate: Callable[[], object], timeout_s: float = 8.0) -> None:
        """Poll ``predicate`` (sync, may read ``await kit.refresh()`` results) until true."""
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout_s
        while True:
            await self.refresh()
            if predicate():
                return
            if loop.time() > deadline:
                raise AssertionError(f"timed out after {timeout_s} s; robots {self._robot_cache}")
            await asyncio.sleep(0.02)

    async def refresh(self) -> None:
        r = await self.http.get("/api/v1/robots", headers=self.auth("admin"))
        self._robot_cache = {robot["id"]: robot["status"] for robot in r.json()}

    async def ride(self, ride_id: str) -> dict[str, Any]:
        r = await self.http.get(f"/api/v1/rides/{ride_id}", headers=self.auth())
        assert r.status_code == 200, r.text
        return r.json()  # type: ignore[no-any-return]

    async def ride_until(self, ride_id: str, status: str, timeout_s: float = 8.0) -> dict[str, Any]:
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout_s
        while True:
            ride = await self.ride(ride_id)
            if ride["status"] == status:
                return ride
            if loop.time() > deadline:
                history = [e["to_status"] for e in ride["events"]]
                raise AssertionError(f"ride {ride_id} is {ride['status']}, not {status}: {history}")
            await asyncio.sleep(0.02)

    async def request_ride(self, pickup: str, destination: str, **extra: Any) -> dict[str, Any]:
        body = {"pickup": pickup, "destination": destination, **extra}
        r = await self.http.post("/api/v1/rides", json=body, headers=self.auth())
        assert r.status_code == 201, r.text
        return r.json()  # type: ignore[no-any-return]


@asynccontextmanager
async def running(
    target: DatabaseTarget,
    hospital: HospitalMap,
    *,
    agents: tuple[str, ...] = (),
    **settings: Any,
) -> AsyncIterator[Kit]:
    """The dispatcher serving on a free loopback port, with tokens for ``agents``."""
    tokens = await make_tokens(target, list(agents))
    options: dict[str, Any] = {
        "database_url": target.url,
        "database_schema": target.schema,
        "heartbeat_timeout_s": 1.0,
        "assignment_interval_s": 0.2,
        "access_log": False,
    }
    options.update(settings)
    app = create_app(Settings(**options), hospital=hospital)
    port = free_port()
    config = uvicorn_config(
        app, app.state.dispatcher.settings, port=port, log_level="warning", ws_ping_interval=None
    )
    server = DispatcherServer(config, dispatcher=app.state.dispatcher)
    task = asyncio.create_task(server.serve())
    while not server.started:
        if task.done():
            task.result()
        await asyncio.sleep(0.01)
    http = httpx.AsyncClient(base_url=f"http://127.0.0.1:{port}", timeout=10.0)
    kit = Kit(app=app, port=port, tokens=tokens, http=http)
    try:
        yield kit
    finally:
        # The dispatcher stops first, as in production: agents outlive it and reconnect.
        server.should_exit = True
        await asyncio.wait_for(task, 10.0)
        for client, agent_task in kit._tasks:
            await client.close()
            agent_task.cancel()
        for agent in kit.agents.values():
            agent.stop()
        await http.aclose()
