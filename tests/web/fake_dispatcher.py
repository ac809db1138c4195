"""A stand-in for the dispatcher's public API, served by uvicorn on loopback.

It implements only the documented contract the dashboard consumes (map, robots,
rides, robot commands, the events WebSocket with ``?token=``), keeps state in
memory, and can be stopped and started again on the same port to play a
dispatcher restart.
"""

from __future__ import annotations

import asyncio
import contextlib
import socket
import threading
import time
import uuid
from datetime import UTC, datetime
from typing import Any

import uvicorn
from fastapi import FastAPI, Header, HTTPException, WebSocket, WebSocketDisconnect
from pydantic import BaseModel, ConfigDict, Field

STAFF = "staff-token"
ADMIN = "admin-token"


class _RideCreate(BaseModel):
    model_config = ConfigDict(extra="forbid")
    pickup: str = Field(min_length=1)
    destination: str = Field(min_length=1)
    priority: str = "normal"
    wheelchair_model: str | None = None


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return int(s.getsockname()[1])


def _now() -> str:
    return datetime.now(UTC).isoformat()


class FakeDispatcher:
    def __init__(self, map_document: dict[str, Any], *, port: int | None = None) -> None:
        self.map_document = map_document
        self.port = port or free_port()
        self.robots: dict[str, dict[str, Any]] = {}
        self.rides: dict[str, dict[str, Any]] = {}
        self.commands: list[tuple[str, str]] = []
        self.seq = 0
        self._subscribers: set[WebSocket] = set()
        self._server: uvicorn.Server | None = None
        self._thread: threading.Thread | None = None
        self._loop: asyncio.AbstractEventLoop | None = None
        self.app = self._build_app()

    @property
    def url(self) -> str:
        return f"http://127.0.0.1:{self.port}"

    def add_robot(self, robot_id: str, x: float, y: float, status: str = "idle") -> None:
        self.robots[robot_id] = {
            "id": robot_id,
            "name": robot_id.upper(),
            "status": status,
            "connected": True,
            "battery_soc": 0.8,
            "pose": {"x": x, "y": y, "yaw_rad": 0.0},
            "mode": "standalone",
            "speed_mps": 0.0,
            "cross_track_m": None,
            "ride_id": None,
            "last_seen_at": _now(),
        }

    def _auth(self, authorization: str | None, *allowed: str) -> None:
        token = (authorization or "").removeprefix("Bearer ").strip()
        if not token:
            raise HTTPException(401, "missing bearer token")
        if token not in allowed:
            raise HTTPException(403, "this token may not do that")

    def _build_app(self) -> FastAPI:
        app = FastAPI()

        @app.get("/api/v1/map")
        def read_map(authorization: str | None = Header(None)) -> dict[str, Any]:
            self._auth(authorization, STAFF, ADMIN)
            return self.map_document

        @app.get("/api/v1/robots")
        def read_robots(authorization: str | None = Header(None)) -> list[dict[str, Any]]:
            self._auth(authorization, STAFF, ADMIN)
            return list(self.robots.values())

        @app.get("/api/v1/rides")
        def read_rides(limit: int = 50, authorization: str | None = Header(None)) -> dict[str, Any]:
            self._auth(authorization, STAFF, ADMIN)
            return {"items": list(self.rides.values())[-limit:], "next_cursor": None}

        @app.post("/api/v1/rides", status_code=201)
        async def create_ride(
            body: _RideCreate, authorization: str | None = Header(None)
        ) -> dict[str, Any]:
            self._auth(authorization, STAFF, ADMIN)
            names = {s["name"] for s in self.map_document.get("stations", [])}
            for field in ("pickup", "destination"):
                if getattr(body, field) not in names:
                    raise HTTPException(422, f"{field}: unknown station {getattr(body, field)!r}")
            if body.pickup == body.destination:
                raise HTTPException(422, "destination: must differ from pickup")
            ride = {
                "id": uuid.uuid4().hex,
                "status": "queued",
                **body.model_dump(),
                "robot_id": None,
                "failure_reason": None,
                "created_at": _now(),
                "updated_at": _now(),
            }
            self.rides[ride["id"]] = ride
            await self._broadcast("ride.updated", ride)
            return ride

        @app.post("/api/v1/robots/{robot_id}/{action}")
        def command(
            robot_id: str, action: str, authorization: str | None = Header(None)
        ) -> dict[str, str]:
            self._auth(authorization, ADMIN)
            if robot_id not in self.robots:
                raise HTTPException(404, f"no robot {robot_id!r}")
            self.commands.append((robot_id, action))
            return {"status": "accepted"}

        @app.websocket("/api/v1/events")
        async def events(ws: WebSocket, token: str = "") -> None:
            if token not in (STAFF, ADMIN):
                await ws.close(code=4401)
                return
            await ws.accept()
            self._subscribers.add(ws)
            try:
                while True:
                    await ws.receive_text()
            except WebSocketDisconnect:
                pass
            finally:
                self._subscribers.discard(ws)

        return app

    async def _broadcast(self, event_type: str, data: dict[str, Any]) -> None:
        self.seq += 1
        message = {"type": event_type, "seq": self.seq, "at": _now(), "data": data}
        for ws in list(self._subscribers):
            with contextlib.suppress(Exception):
                await ws.send_json(message)

    def publish(self, event_type: str, data: dict[str, Any]) -> None:
        """Send one event to every subscriber (callable from any thread)."""
        assert self._loop is not None
        asyncio.run_coroutine_threadsafe(self._broadcast(event_type, data), self._loop).result(5)

    def subscribers(self) -> int:
        return len(self._subscribers)

    def start(self) -> None:
        config = uvicorn.Config(
            self.app, host="127.0.0.1", port=self.port, log_level="warning", lifespan="off"
        )
        self._server = uvicorn.Server(config)

        def serve() -> None:
            self._loop = asyncio.new_event_loop()
            self._loop.run_until_complete(self._server.serve())  # type: ignore[union-attr]

        self._thread = threading.Thread(target=serve, daemon=True)
        self._thread.start()
        deadline = time.monotonic() + 10
        while not self._server.started:
            if time.monotonic() > deadline:
                raise RuntimeError("fake dispatcher did not start")
            time.sleep(0.02)

    def stop(self) -> None:
        """Shut down like a dispatcher that goes away: connections drop."""
        assert self._server is not None and self._thread is not None
        self._server.should_exit = True
        self._server.force_exit = True
        self._thread.join(10)
        self._subscribers.clear()
        self.seq = 0
