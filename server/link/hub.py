"""The dispatcher's end of every agent link.

``LinkHub.serve`` runs one robot's WebSocket from accept to close::

    agent                              hub                               listener
      | -- connect (Bearer token) -->   | authenticate_token: agent of this robot?
      | -- hello ------------------->   | register (replaces an older link, 4409)
      | <-- ack(up_to_seq) ----------   |   events already applied: drop them
      |                                 | -- on_connect(robot, hello) ------> |
      | -- event(seq) -------------->   | new seq? -- on_event -------------> |
      | <-- ack(seq) ----------------   |   (a replayed duplicate is only re-acked)
      | -- state / telemetry ------->   | -- on_state / on_telemetry -------> |
      | <-- heartbeat (every 1 s) ---   |
      |   ... silent > timeout ...      | close 4408 -- on_disconnect ------> |

Orders and instant actions go the other way through ``send_order`` and
``send_instant_action``. A bad frame, or one the listener refuses
(``FrameRefused``), is answered with an ``error`` frame naming the field; the
link stays up. Everything runs on the app's event loop.
"""

from __future__ import annotations

import asyncio
import logging
import re
from dataclasses import dataclass
from typing import Any

from starlette.websockets import WebSocket

from protocol.agent_link import (
    ROBOT_ID_PATTERN,
    Ack,
    Connection,
    Event,
    Heartbeat,
    Hello,
    InstantAction,
    LinkError,
    LinkMessageError,
    Message,
    Order,
    State,
    Telemetry,
    parse_message,
)
from protocol.link_clock import LOOP_CLOCK, LinkClock
from server.link.auth import SessionFactory, authenticate_agent
from server.link.connection import AgentConnection, ConnectionState, close_reason
from server.link.errors import (
    CLOSE_BY_DISPATCHER,
    CLOSE_GOING_AWAY,
    CLOSE_HEARTBEAT_TIMEOUT,
    CLOSE_INTERNAL_ERROR,
    CLOSE_NORMAL,
    CLOSE_PROTOCOL_ERROR,
    CLOSE_REPLACED,
    AgentNotConnected,
    FrameRefused,
    LinkRefused,
)
from server.link.listener import AgentListener
from server.link.seq_store import EventSeqStore, MemoryEventSeqStore

log = logging.getLogger("towfleet.link")


@dataclass(frozen=True)
class LinkSettings:
    heartbeat_interval_s: float = 1.0  # [s] the hub's own heartbeat to each agent
    heartbeat_timeout_s: float = 5.0  # [s] an agent silent this long is disconnected
    hello_timeout_s: float = 5.0  # [s] time allowed between accept and the hello

    @classmethod
    def from_settings(cls, settings: Any) -> LinkSettings:
        """From the dispatcher's ``Settings`` (its ``heartbeat_timeout_s``)."""
        timeout_s = float(settings.heartbeat_timeout_s)
        return cls(heartbeat_interval_s=min(1.0, timeout_s / 3.0), heartbeat_timeout_s=timeout_s)


class LinkHub:
    """Open links by robot id; delivers agent frames to one ``AgentListener``."""

    def __init__(
        self,
        listener: AgentListener,
        session_factory: SessionFactory,
        *,
        settings: LinkSettings | None = None,
        seq_store: EventSeqStore | None = None,
        clock: LinkClock = LOOP_CLOCK,
    ) -> None:
        self.listener = listener
        self.settings = settings or LinkSettings()
        self._session_factory = session_factory
        self._seq: EventSeqStore = seq_store or MemoryEventSeqStore()
        self._links: dict[str, AgentConnection] = {}
        self._states: dict[str, ConnectionState] = {}
        self._clock = clock  # hello timeout, heartbeats, heartbeat timeout

    # -- what the services call ---------------------------------------------------------

    def is_connected(self, robot_id: str) -> bool:
        return robot_id in self._links

    def connected_robots(self) -> list[str]:
        return sorted(self._links)

    def link_tokens(self) -> dict[str, str]:
        """Robot id -> id of the token its open link was opened with."""
        return {robot_id: link.token_id for robot_id, link in self._links.items()}

    def connection_state(self, robot_id: str) -> ConnectionState:
        """VDA 5050 style: online, offline (closed on purpose) or connection_broken."""
        return self._states.get(robot_id, "offline")

    async def send_order(self, robot_id: str, order: Order) -> None:
        await self._link(robot_id).send(order)

    async def send_instant_action(self, robot_id: str, action: InstantAction) -> None:
        await self._link(robot_id).send(action)

    async def disconnect(self, robot_id: str, *, reason: str) -> bool:
        """Close a robot's link (4410); False if it had none."""
        link = self._links.get(robot_id)
        if link is None:
            return False
        await link.close(CLOSE_BY_DISPATCHER, reason)
        return True

    async def close_all(self, *, reason: str = "dispatcher shutting down") -> None:
        await asyncio.gather(*(c.close(CLOSE_GOING_AWAY, reason) for c in self._links.values()))

    def _link(self, robot_id: str) -> AgentConnection:
        link = self._links.get(robot_id)
        if link is None:
            raise AgentNotConnected(robot_id)
        return link

    # -- one connection -----------------------------------------------------------------

    async def serve(self, websocket: WebSocket, robot_id: str, token: str | None) -> None:
        """Run one agent's link until it closes (called by the WebSocket route)."""
        await websocket.accept()
        try:
            if not re.match(ROBOT_ID_PATTERN, robot_id):
                raise LinkRefused(CLOSE_PROTOCOL_ERROR, f"robot id {robot_id!r} is not valid")
            principal = await authenticate_agent(self._session_factory, token, robot_id)
            hello = await self._receive_hello(websocket, robot_id)
        except LinkRefused as exc:
            log.info("agent link of robot %s refused: %s", robot_id, exc.reason)
            await _refuse(websocket, exc)
            return
        if hello is None:
            return
        conn = AgentConnection(
            websocket,
            robot_id,
            hello.agent_session,
            token_id=principal.token_id,
            send_timeout_s=self.settings.heartbeat_timeout_s,
        )
        await self._register(conn)
        heartbeats = asyncio.create_task(self._send_heartbeats(conn))
        try:
            last = await self._seq.last_applied(robot_id, hello.agent_session)
            await conn.send(Ack(agent_session=hello.agent_session, up_to_seq=last))
            await self.listener.on_connect(robot_id, hello)
            await self._receive_loop(conn)
        except AgentNotConnected:
            pass
        except Exception:
            log.exception("agent link of robot %s failed", robot_id)
            await conn.close(CLOSE_INTERNAL_ERROR, "dispatcher error; reconnect")
        finally:
            heartbeats.cancel()
            await self._unregister(conn)

    async def _receive_hello(self, websocket: WebSocket, robot_id: str) -> Hello | None:
        try:
            frame = await self._clock.wait_for(websocket.receive(), self.settings.hello_timeout_s)
        except TimeoutError:
            raise LinkRefused(CLOSE_PROTOCOL_ERROR, "no hello received in time") from None
        if frame["type"] == "websocket.disconnect":
            return None
        try:
            message = parse_message(frame.get("text") or frame.get("bytes") or b"")
        except LinkMessageError as exc:
            raise LinkRefused(CLOSE_PROTOCOL_ERROR, str(exc)) from None
        if not isinstance(message, Hello):
            raise LinkRefused(
                CLOSE_PROTOCOL_ERROR, f"the first frame must be a hello, not {message.type!r}"
            )
        if message.robot_id != robot_id:
            raise LinkRefused(
                CLOSE_PROTOCOL_ERROR,
                f"hello.robot_id {message.robot_id!r} is not this link's robot {robot_id!r}",
            )
        return message

    async def _register(self, conn: AgentConnection) -> None:
        old = self._links.get(conn.robot_id)
        self._links[conn.robot_id] = conn
        self._states[conn.robot_id] = "online"
        log.info("robot %s online (agent session %s)", conn.robot_id, conn.agent_session)
        if old is not None:
            await old.close(CLOSE_REPLACED, "replaced by a newer link of this robot")

    async def _unregister(self, conn: AgentConnection) -> None:
        await conn.close(CLOSE_NORMAL, "link closed")
        if self._links.get(conn.robot_id) is not conn:
            return  # replaced: the newer link owns the robot now
        del self._links[conn.robot_id]
        on_purpose = conn.close_code in (CLOSE_NORMAL, CLOSE_BY_DISPATCHER, CLOSE_GOING_AWAY)
        self._states[conn.robot_id] = "offline" if on_purpose else "connection_broken"
        log.info("robot %s %s", conn.robot_id, self._states[conn.robot_id])
        try:
            await self.listener.on_disconnect(conn.robot_id)
        except Exception:
            log.exception("listener failed on disconnect of robot %s", conn.robot_id)

    async def _send_heartbeats(self, conn: AgentConnection) -> None:
        try:
            while True:
                await self._clock.sleep(self.settings.heartbeat_interval_s)
                await conn.send(Heartbeat())
        except AgentNotConnected:
            return

    async def _receive_loop(self, conn: AgentConnection) -> None:
        timeout_s = self.settings.heartbeat_timeout_s
        while True:
            try:
                frame = await self._clock.wait_for(conn.websocket.receive(), timeout_s)
            except TimeoutError:
                await conn.close(
                    CLOSE_HEARTBEAT_TIMEOUT,
                    f"heartbeat timeout: nothing received for {timeout_s:g} s",
                )
                return
            if frame["type"] == "websocket.disconnect":
                conn.peer_closed(int(frame.get("code") or 1006))
                return
            try:
                message = parse_message(frame.get("text") or frame.get("bytes") or b"")
            except LinkMessageError as exc:
                await conn.send(
                    LinkError(code="invalid_message", field=exc.field, reason=exc.reason)
                )
                continue
            if not await self._dispatch(conn, message):
                return

    async def _dispatch(self, conn: AgentConnection, message: Message) -> bool:
        """Handle one agent frame; False ends the link."""
        if isinstance(message, Heartbeat):
            return True
        if isinstance(message, Event):
            return await self._apply_event(conn, message)
        if isinstance(message, State | Telemetry):
            if message.robot_id != conn.robot_id:
                await _wrong_robot(conn, message.type, message.robot_id)
                return True
            await self._notify(conn, message)
            return True
        if isinstance(message, Connection):
            if message.state == "offline":
                await conn.close(CLOSE_NORMAL, "agent went offline")
                return False
            return True
        reason = f"a {message.type!r} frame is not sent by agents"
        if isinstance(message, Hello):
            reason = "hello is sent once, as the first frame of a link"
        await conn.send(LinkError(code="unexpected_message", field="type", reason=reason))
        return True

    async def _notify(self, conn: AgentConnection, message: State | Telemetry) -> None:
        try:
            if isinstance(message, State):
                await self.listener.on_state(conn.robot_id, message)
            else:
                await self.listener.on_telemetry(conn.robot_id, message)
        except FrameRefused as exc:
            await _refuse_frame(conn, message.type, exc)
        except Exception:
            log.exception("listener failed on %s of robot %s", message.type, conn.robot_id)

    async def _apply_event(self, conn: AgentConnection, event: Event) -> bool:
        if event.robot_id != conn.robot_id:
            await _wrong_robot(conn, "event", event.robot_id)
            return True
        if event.agent_session != conn.agent_session:
            reason = f"agent_session {event.agent_session!r} is not this link's (from its hello)"
            await conn.send(
                LinkError(code="invalid_message", field="event.agent_session", reason=reason)
            )
            return True
        last = await self._seq.last_applied(conn.robot_id, conn.agent_session)
        if event.seq <= last:
            await conn.send(Ack(agent_session=conn.agent_session, up_to_seq=last))
            return True
        if event.seq > last + 1:
            log.warning(
                "robot %s: events %d..%d were not applied (lost, or refused)",
                conn.robot_id,
                last + 1,
                event.seq - 1,
            )
        try:
            await self.listener.on_event(conn.robot_id, event)
        except FrameRefused as exc:
            await _refuse_frame(conn, f"event {event.seq}", exc)
            return True  # not acknowledged: a replay is judged again
        except Exception:
            log.exception("listener failed on event %d of robot %s", event.seq, conn.robot_id)
            await conn.close(CLOSE_INTERNAL_ERROR, f"event {event.seq} not applied; send it again")
            return False
        await self._seq.mark_applied(conn.robot_id, conn.agent_session, event.seq)
        await conn.send(Ack(agent_session=conn.agent_session, up_to_seq=event.seq))
        return True


async def _refuse_frame(conn: AgentConnection, what: str, exc: FrameRefused) -> None:
    log.info("robot %s: %s refused: %s", conn.robot_id, what, exc)
    error = LinkError(code="invalid_message", field=exc.field[:200], reason=exc.reason[:500])
    await conn.send(error)


async def _wrong_robot(conn: AgentConnection, what: str, robot_id: str) -> None:
    reason = f"robot_id {robot_id!r} is not this link's robot {conn.robot_id!r}"
    await conn.send(LinkError(code="wrong_robot", field=f"{what}.robot_id", reason=reason))


async def _refuse(websocket: WebSocket, exc: LinkRefused) -> None:
    try:
        if exc.code == CLOSE_PROTOCOL_ERROR:
            error = LinkError(code="invalid_message", field="hello", reason=exc.reason[:500])
            await websocket.send_text(error.model_dump_json())
        await websocket.close(exc.code, close_reason(exc.reason))
    except Exception:  # the peer may already be gone; nothing left to tell it
        log.debug("could not close refused link", exc_info=True)
