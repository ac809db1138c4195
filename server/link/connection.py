"""One open agent link: a WebSocket with serialised sends and a close that never raises."""

from __future__ import annotations

import asyncio
import contextlib
from typing import Literal

from pydantic import BaseModel
from starlette.websockets import WebSocket, WebSocketDisconnect

from protocol.agent_link import encode_message
from server.link.errors import AgentNotConnected

MAX_CLOSE_REASON_BYTES = 123  # RFC 6455: a close frame's reason fits in 123 bytes
ConnectionState = Literal["online", "offline", "connection_broken"]


def close_reason(text: str) -> str:
    """``text`` cut to fit a close frame, on a UTF-8 character boundary."""
    data = text.encode("utf-8")
    if len(data) <= MAX_CLOSE_REASON_BYTES:
        return text
    return data[: MAX_CLOSE_REASON_BYTES - 3].decode("utf-8", errors="ignore") + "..."


class AgentConnection:
    """The hub's handle on one robot's live WebSocket."""

    def __init__(
        self,
        websocket: WebSocket,
        robot_id: str,
        agent_session: str,
        *,
        token_id: str,
        send_timeout_s: float,
    ) -> None:
        self.websocket = websocket
        self.send_timeout_s = send_timeout_s
        self.robot_id = robot_id
        self.agent_session = agent_session
        self.token_id = token_id  # of the agent token the link was opened with
        self.closed = False
        self.close_code: int | None = None
        self._send_lock = asyncio.Lock()

    async def send(self, message: BaseModel) -> None:
        """Send one frame; ``AgentNotConnected`` if the link is gone or stalls past the timeout."""
        text = encode_message(message)
        async with self._send_lock:
            if self.closed:
                raise AgentNotConnected(self.robot_id)
            try:
                # A peer that stopped reading fills the TCP buffer; give up rather than hang.
                await asyncio.wait_for(self.websocket.send_text(text), self.send_timeout_s)
            except (WebSocketDisconnect, RuntimeError, OSError, TimeoutError):
                self.peer_closed(1006)
                raise AgentNotConnected(self.robot_id) from None

    def peer_closed(self, code: int) -> None:
        """The other side closed (or vanished, 1006): nothing more can be sent."""
        if not self.closed:
            self.closed = True
            self.close_code = code

    async def close(self, code: int, reason: str) -> None:
        """Close once; later calls and a peer that is already gone are ignored."""
        async with self._send_lock:
            if self.closed:
                return
            self.closed = True
            self.close_code = code
            with contextlib.suppress(WebSocketDisconnect, RuntimeError, OSError, TimeoutError):
                await asyncio.wait_for(
                    self.websocket.close(code, close_reason(reason)), self.send_timeout_s
                )
