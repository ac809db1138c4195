"""A real dispatcher link on loopback: uvicorn serving the link router.

The only stand-in is ``RecordingListener``, a test double of the
``AgentListener`` interface that records what the hub delivers.
"""

from __future__ import annotations

import asyncio
import socket
from collections.abc import Callable
from dataclasses import dataclass, field

import uvicorn
from fastapi import FastAPI

from protocol.agent_link import Event, Hello, State, Telemetry
from server.link import LinkHub, LinkSettings, router

FAST_LINK = LinkSettings(heartbeat_interval_s=0.1, heartbeat_timeout_s=0.6, hello_timeout_s=1.0)


async def until(predicate: Callable[[], bool], what: str, timeout_s: float = 5.0) -> None:
    """Poll for something real (a frame on a socket, a task's next step) to happen."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + timeout_s
    while not predicate():
        if loop.time() > deadline:
            raise AssertionError(f"timed out waiting for {what}")
        await asyncio.sleep(0.01)


@dataclass
class RecordingListener:
    """Records every listener call in order: ("connect", robot, hello) and so on."""

    calls: list[tuple[str, str, object]] = field(default_factory=list)
    fail_event_seqs: set[int] = field(default_factory=set)  # on_event raises once for these

    def _record(self, kind: str, robot_id: str, payload: object) -> None:
        self.calls.append((kind, robot_id, payload))

    async def on_connect(self, robot_id: str, hello: Hello) -> None:
        self._record("connect", robot_id, hello)

    async def on_disconnect(self, robot_id: str) -> None:
        self._record("disconnect", robot_id, None)

    async def on_state(self, robot_id: str, state: State) -> None:
        self._record("state", robot_id, state)

    async def on_event(self, robot_id: str, event: Event) -> None:
        if event.seq in self.fail_event_seqs:
            self.fail_event_seqs.discard(event.seq)
            raise RuntimeError(f"database unavailable for event {event.seq}")
        self._record("event", robot_id, event)

    async def on_telemetry(self, robot_id: str, telemetry: Telemetry) -> None:
        self._record("telemetry", robot_id, telemetry)

    def of(self, kind: str) -> list[object]:
        return [payload for k, _, payload in self.calls if k == kind]

    def kinds(self) -> list[str]:
        return [k for k, _, _ in self.calls if k != "state"]

    async def wait_for(self, predicate: Callable[[], bool], timeout_s: float = 5.0) -> None:
        loop = asyncio.get_running_loop()
        deadline = loop.time() + timeout_s
        while not predicate():
            if loop.time() > deadline:
                raise AssertionError(f"timed out; calls so far: {self.kinds()}")
            await asyncio.sleep(0.01)


@dataclass(frozen=True)
class Tokens:
    r1: str
    r2: str
    staff: str


class LoopbackDispatcher:
    """uvicorn serving the link router on 127.0.0.1; can stop and start on the same port."""

    def __init__(self, hub: LinkHub) -> None:
        self.hub = hub
        self.app = FastAPI()
        self.app.include_router(router)
        self.app.state.link_hub = hub
        probe = socket.socket()
        probe.bind(("127.0.0.1", 0))
        self.port = probe.getsockname()[1]
        probe.close()
        self._server: uvicorn.Server | None = None
        self._task: asyncio.Task[None] | None = None

    @property
    def url(self) -> str:
        return f"ws://127.0.0.1:{self.port}"

    def link(self, robot_id: str) -> str:
        return f"{self.url}/api/v1/agents/{robot_id}/link"

    async def start(self) -> None:
        sock = socket.socket(socket.AF_INET, socket.SOCK_STREAM)
        sock.setsockopt(socket.SOL_SOCKET, socket.SO_REUSEADDR, 1)
        sock.bind(("127.0.0.1", self.port))
        config = uvicorn.Config(
            self.app, log_level="warning", lifespan="off", ws_ping_interval=None
        )
        self._server = uvicorn.Server(config)
        self._task = asyncio.create_task(self._server.serve(sockets=[sock]))
        while not self._server.started:
            if self._task.done():
                self._task.result()
            await asyncio.sleep(0.01)

    async def stop(self) -> None:
        if self._server is None or self._task is None:
            return
        self._server.should_exit = True
        await self._task
        self._server = self._task = None
