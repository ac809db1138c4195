"""``WS /api/v1/events``: ride and robot changes as JSON envelopes, for dashboards.

Each text frame is ``{"type", "seq", "at", "data"}`` with type ``ride.updated``,
``robot.updated`` (data: the RidePublic / RobotPublic) or ``robot.telemetry``
(the agent's latest pose, waypoints, arc, thumbnail, cross-track error).
Authenticate with ``?token=`` (browsers cannot set headers on a WebSocket) or
``Authorization: Bearer``; viewer, staff or admin. ``?since=SEQ`` replays kept events
after SEQ; ``?types=ride.updated,robot.updated`` filters. A bad ``since`` or
``types`` is refused with a 422 before the handshake completes
(``server.api.errors``); which browsers may connect is ``server.api.websocket_guard``'s. A stream whose
token is revoked is closed with 4401 "token revoked" within the token cache TTL.
"""

from __future__ import annotations

import asyncio
import contextlib
from typing import Annotated

from fastapi import APIRouter, Query, WebSocket, WebSocketDisconnect

from server.domain.errors import Forbidden, Unauthenticated
from server.security import require_role
from server.services.event_bus import Subscription

router = APIRouter(tags=["events"])
CLOSE_UNAUTHENTICATED = 4401
CLOSE_FORBIDDEN = 4403
CLOSE_TOO_SLOW = 4408
EVENT_TYPES = frozenset({"ride.updated", "robot.updated", "robot.telemetry"})
# Event numbers count every event since the process started, telemetry included (a
# fleet sends hundreds a second), so they are 64-bit: a 32-bit bound would be
# reached within weeks.
MAX_SEQ = 2**63 - 1
Since = Annotated[
    int | None, Query(ge=0, le=MAX_SEQ, description="replay the kept events after this seq")
]
Types = Annotated[
    str | None, Query(max_length=256, description="comma-separated event types to receive")
]


def _token(websocket: WebSocket) -> str | None:
    header = websocket.headers.get("authorization", "")
    scheme, _, value = header.partition(" ")
    if scheme.lower() == "bearer" and value.strip():
        return value.strip()
    return websocket.query_params.get("token") or None


def _types(raw: str | None) -> frozenset[str] | None:
    if not raw:
        return None
    wanted = frozenset(t.strip() for t in raw.split(",") if t.strip())
    return wanted & EVENT_TYPES or None


@router.websocket("/events")
async def stream_events(websocket: WebSocket, since: Since = None, types: Types = None) -> None:
    dispatcher = websocket.app.state.dispatcher
    try:
        principal = await dispatcher.authenticate(_token(websocket))
        require_role(principal, "viewer")
    except (Unauthenticated, Forbidden) as exc:
        code = CLOSE_UNAUTHENTICATED if isinstance(exc, Unauthenticated) else CLOSE_FORBIDDEN
        await websocket.accept()  # a close code needs an open socket
        await websocket.close(code, exc.reason[:120])
        return
    # subscribed before the handshake completes: a client acting as soon as it is
    # connected (a ride requested) is sure to see the events of what it did
    sub = dispatcher.bus.subscribe(since=since, types=_types(types), token_id=principal.token_id)
    reader: asyncio.Task[None] | None = None
    try:
        await websocket.accept()
        reader = asyncio.create_task(_drain(websocket, sub))
        await _pump(websocket, sub)
    finally:
        if reader is not None:
            reader.cancel()
        sub.close()


async def _pump(websocket: WebSocket, sub: Subscription) -> None:
    try:
        async for event in sub:
            await websocket.send_text(event.text)
        if sub.overflowed:
            await websocket.close(
                CLOSE_TOO_SLOW, f"fell behind; reconnect with since={sub.last_seq}"
            )
        elif sub.revoked:
            await websocket.close(CLOSE_UNAUTHENTICATED, "token revoked")
    except (WebSocketDisconnect, RuntimeError, OSError):
        return


async def _drain(websocket: WebSocket, sub: Subscription) -> None:
    """Read (and ignore) client frames; a client's close ends the subscription at once."""
    with contextlib.suppress(WebSocketDisconnect, RuntimeError, OSError):
        while True:
            message = await websocket.receive()
            if message["type"] == "websocket.disconnect":
                break
    sub.close()
