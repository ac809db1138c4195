"""The agent's end of the agent link (docs/agent-link.md): one WebSocket to the dispatcher.

``AgentLinkClient.run()`` keeps the link up until ``close()``:

- connects with ``Authorization: Bearer <agent token>`` and sends a hello
  carrying the order progress the ``LinkHandler`` reports;
- waits for the dispatcher's first ack, drops events it already applied and
  replays the rest in order; then streams state at ``state_rate_hz`` (5 Hz)
  and a heartbeat every ``heartbeat_interval_s``;
- hands orders and instant actions to the handler;
- reconnects with exponential backoff and jitter when the link breaks or the
  dispatcher falls silent, except after a fatal close (bad token, wrong
  robot): then ``run()`` raises ``LinkClosedError``;
- given several dispatcher URLs (replicas, docs/deployment.md), tries the one it
  had first and moves on to the next whenever one cannot be reached.

Events get seq 1, 2, 3 ... within this client's ``agent_session`` and stay
buffered (up to ``max_buffered_events``) until acknowledged, so none is lost
to a disconnect and none is applied twice.
"""

from __future__ import annotations

import asyncio
import contextlib
import logging
import random
import secrets
from collections import deque
from collections.abc import Awaitable, Sequence
from dataclasses import dataclass
from typing import Protocol
from urllib.parse import urlsplit, urlunsplit

from pydantic import BaseModel
from websockets.asyncio.client import ClientConnection, connect
from websockets.exceptions import ConnectionClosed, InvalidHandshake, InvalidURI

from protocol.agent_link import (
    FATAL_CLOSE_CODES,
    LINK_PATH,
    MAX_MESSAGE_BYTES,
    Ack,
    Connection,
    Event,
    EventKind,
    Heartbeat,
    Hello,
    InstantAction,
    LinkError,
    LinkMessageError,
    ObstacleKind,
    Order,
    OrderProgress,
    Point,
    Pose,
    State,
    Telemetry,
    encode_message,
    parse_message,
)
from protocol.errors import TowFleetError
from protocol.link_clock import LOOP_CLOCK, LinkClock

log = logging.getLogger("towfleet.agent.link")
AGENT_VERSION = "towfleet-agent/0.1"


class LinkHandler(Protocol):
    """What the agent gives its link client (called on the client's event loop)."""

    def current_state(self) -> State | None:
        """The state to send now (None: skip this tick)."""

    def current_progress(self) -> OrderProgress | None:
        """Order progress for the hello, so the dispatcher can reconcile after a reconnect."""

    async def on_order(self, order: Order) -> None:
        """A new order or an order update; return quickly (start the work, do not await it)."""

    async def on_instant_action(self, action: InstantAction) -> None:
        """pause, resume, cancel, estop or release_estop; return quickly."""


@dataclass(frozen=True)
class LinkClientSettings:
    state_rate_hz: float = 5.0  # [Hz] state frames; 0 disables them
    heartbeat_interval_s: float = 1.0  # [s] heartbeat frames; 0 disables them
    silence_timeout_s: float = 5.0  # [s] a dispatcher silent this long is presumed gone
    open_timeout_s: float = 5.0  # [s] TCP + WebSocket handshake + first ack
    backoff_initial_s: float = 0.2  # [s] first wait before reconnecting
    backoff_max_s: float = 10.0  # [s] the wait doubles up to this
    max_buffered_events: int = 1000  # unacknowledged events kept for replay


class LinkClosedError(TowFleetError):
    """The dispatcher closed the link for good (``code`` 4400/4401/4403); do not retry."""

    def __init__(self, code: int, reason: str) -> None:
        super().__init__(f"agent link closed by the dispatcher ({code}): {reason}")
        self.code = code
        self.reason = reason


def link_url(url: str, robot_id: str) -> str:
    """The robot's link URL from a dispatcher URL: ``ws://host:8000`` gets the link path.

    ``http``/``https`` become ``ws``/``wss``; a URL with a path is used as given.
    """
    parts = urlsplit(url)
    scheme = {"http": "ws", "https": "wss"}.get(parts.scheme, parts.scheme)
    if scheme not in ("ws", "wss") or not parts.netloc:
        raise ValueError(
            f"dispatcher URL {url!r} must look like ws://HOST:PORT (or wss, http, https)"
        )
    path = parts.path if parts.path not in ("", "/") else LINK_PATH.format(robot_id=robot_id)
    return urlunsplit((scheme, parts.netloc, path, parts.query, ""))


class AgentLinkClient:
    """Keeps one robot's link to the dispatcher; see the module docstring."""

    def __init__(
        self,
        url: str | Sequence[str],
        robot_id: str,
        token: str,
        handler: LinkHandler,
        *,
        settings: LinkClientSettings | None = None,
        agent_version: str = AGENT_VERSION,
        clock: LinkClock = LOOP_CLOCK,
    ) -> None:
        urls = [url] if isinstance(url, str) else list(url)
        if not urls:
            raise ValueError("dispatcher URL: give at least one")
        self.urls = [link_url(u, robot_id) for u in urls]
        self._url_index = 0
        self.robot_id = robot_id
        self.agent_session = secrets.token_hex(8)
        self.settings = settings or LinkClientSettings()
        self.errors: deque[LinkError] = deque(maxlen=20)  # error frames, for diagnostics
        self.connections = 0  # successful links so far (1 + reconnects)
        self.last_close: tuple[int, str] | None = None  # (code, reason) of the last close
        self._token = token
        self._handler = handler
        self._agent_version = agent_version
        self._clock = clock  # states, heartbeats, silence timeout, backoff
        self._buffer: deque[Event] = deque()
        self._next_seq = 1
        self._sent_upto = 0
        self._ws: ClientConnection | None = None
        self._send_lock = asyncio.Lock()
        self._flush_lock = asyncio.Lock()
        self._connected = asyncio.Event()
        self._closing = asyncio.Event()

    # -- public -------------------------------------------------------------------------

    @property
    def connected(self) -> bool:
        return self._connected.is_set()

    @property
    def url(self) -> str:
        """The dispatcher URL the link uses now (or tries next)."""
        return self.urls[self._url_index]

    @property
    def unacked_events(self) -> tuple[Event, ...]:
        return tuple(self._buffer)

    async def wait_connected(self, timeout_s: float) -> None:
        await asyncio.wait_for(self._connected.wait(), timeout_s)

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
    ) -> Event:
        """Number, buffer and (if connected) send an event; it is kept until acked."""
        event = Event(
            robot_id=self.robot_id,
            agent_session=self.agent_session,
            seq=self._next_seq,
            kind=kind,
            order_id=order_id,
            node_id=node_id,
            station=station,
            reason=reason,
            pose=pose,
            tag_id=tag_id,
            obstacle=obstacle,
            blocked_for_s=blocked_for_s,
            obstacle_at=obstacle_at,
        )
        self._next_seq += 1
        self._buffer.append(event)
        if len(self._buffer) > self.settings.max_buffered_events:
            lost = self._buffer.popleft()
            log.warning("event buffer full: dropped event %d (%s)", lost.seq, lost.kind)
        if self.connected:
            await self._flush_events()
        return event

    async def send_telemetry(self, telemetry: Telemetry) -> bool:
        """Best effort: sent only while connected, never buffered."""
        return await self._try_send(telemetry)

    async def close(self) -> None:
        """Say "offline" (if the link is up), close it and make ``run()`` return."""
        self._closing.set()
        ws = self._ws
        if ws is None:
            return
        if self.connected:  # before the hello's ack a goodbye would be a protocol error
            await self._try_send(Connection(robot_id=self.robot_id, state="offline"))
        with contextlib.suppress(Exception):
            await ws.close(1000, "agent shutting down")

    async def run(self) -> None:
        """Connect, serve, reconnect with backoff; returns after ``close()``."""
        backoff_s = self.settings.backoff_initial_s
        failures = 0  # attempts in a row that did not link
        while not self._closing.is_set():
            linked = await self._connect_once()
            if self._closing.is_set():
                break
            if linked:
                backoff_s, failures = self.settings.backoff_initial_s, 0
            else:
                failures += 1
                self._url_index = (self._url_index + 1) % len(self.urls)  # try the next one
            wait_s = backoff_s * random.uniform(0.8, 1.2)  # jitter: robots do not stampede
            log.info("agent link down; reconnecting to %s in %.1f s", self.url, wait_s)
            with contextlib.suppress(TimeoutError):  # close() cuts the wait short
                await self._clock.wait_for(self._closing.wait(), wait_s)
            if linked or failures % len(self.urls) == 0:  # the wait grows once per round
                backoff_s = min(self.settings.backoff_max_s, backoff_s * 2.0)

    # -- one connection -----------------------------------------------------------------

    async def _connect_once(self) -> bool:
        """One connection attempt and its session; True if the link came up."""
        headers = {"Authorization": f"Bearer {self._token}"}
        try:
            async with connect(
                self.url,
                additional_headers=headers,
                open_timeout=self.settings.open_timeout_s,
                max_size=MAX_MESSAGE_BYTES,
                proxy=None,
            ) as ws:
                self._ws = ws
                return await self._session(ws)
        except ConnectionClosed as exc:
            code, reason = (exc.rcvd.code, exc.rcvd.reason) if exc.rcvd else (1006, "")
            self.last_close = (code, reason)
            if code in FATAL_CLOSE_CODES:
                raise LinkClosedError(code, reason) from None
            log.info("agent link closed (%d %s)", code, reason)
        except InvalidURI as exc:
            raise ValueError(str(exc)) from None
        except (OSError, TimeoutError, InvalidHandshake) as exc:
            log.info("cannot reach the dispatcher at %s: %s", self.url, exc)
        finally:
            self._ws = None
            self._connected.clear()
        return False

    async def _session(self, ws: ClientConnection) -> bool:
        hello = Hello(
            robot_id=self.robot_id,
            agent_version=self._agent_version,
            agent_session=self.agent_session,
            last_event_seq=self._next_seq - 1,
            progress=self._handler.current_progress(),
        )
        await ws.send(encode_message(hello))
        ack = await asyncio.wait_for(self._first_ack(ws), self.settings.open_timeout_s)
        self._drop_acked(ack)
        self._sent_upto = ack.up_to_seq
        if self._closing.is_set():  # close() came during the handshake
            await ws.close(1000, "agent shutting down")
            return True
        self._connected.set()
        self.connections += 1
        log.info("agent link up (%s), replaying %d events", self.url, len(self._buffer))
        helpers = [asyncio.create_task(self._flush_events())]
        if self.settings.state_rate_hz > 0:
            helpers.append(asyncio.create_task(self._send_states()))
        if self.settings.heartbeat_interval_s > 0:
            helpers.append(asyncio.create_task(self._send_heartbeats()))
        try:
            await self._receive(ws)  # until the link closes or the dispatcher falls silent
        finally:
            for task in helpers:
                task.cancel()
            self._connected.clear()
        return True

    async def _first_ack(self, ws: ClientConnection) -> Ack:
        """Frames until the hello's ack (an error frame before it is recorded)."""
        while True:
            try:
                message = parse_message(await ws.recv())
            except LinkMessageError as exc:
                log.warning("ignored a bad frame from the dispatcher: %s", exc)
                continue
            if isinstance(message, Ack):
                return message
            await self._on_frame(message)

    async def _receive(self, ws: ClientConnection) -> None:
        while True:
            try:
                raw = await self._clock.wait_for(ws.recv(), self.settings.silence_timeout_s)
            except TimeoutError:
                log.warning(
                    "dispatcher silent for %.1f s; reconnecting", self.settings.silence_timeout_s
                )
                await ws.close(4408, "dispatcher silent")
                self.last_close = (4408, "dispatcher silent")
                return
            try:
                message = parse_message(raw)
            except LinkMessageError as exc:
                log.warning("ignored a bad frame from the dispatcher: %s", exc)
                continue
            await self._on_frame(message)

    async def _on_frame(self, message: BaseModel) -> None:
        if isinstance(message, Ack):
            self._drop_acked(message)
        elif isinstance(message, Order):
            await self._safely(self._handler.on_order(message), "order")
        elif isinstance(message, InstantAction):
            await self._safely(self._handler.on_instant_action(message), "instant action")
        elif isinstance(message, LinkError):
            log.warning("dispatcher refused a frame: %s: %s", message.field, message.reason)
            self.errors.append(message)
        elif not isinstance(message, Heartbeat):
            log.warning("ignored an unexpected %r frame", getattr(message, "type", "?"))

    async def _safely(self, call: Awaitable[None], what: str) -> None:
        try:
            await call
        except Exception:
            log.exception("agent failed to handle an %s", what)

    def _drop_acked(self, ack: Ack) -> None:
        if ack.agent_session != self.agent_session:
            return
        while self._buffer and self._buffer[0].seq <= ack.up_to_seq:
            self._buffer.popleft()

    async def _flush_events(self) -> None:
        """Send buffered events not yet sent on this link, in seq order (one flusher at a time)."""
        async with self._flush_lock:
            for event in list(self._buffer):
                if event.seq > self._sent_upto:
                    if not await self._try_send(event):
                        return
                    self._sent_upto = event.seq

    async def _send_states(self) -> None:
        period_s = 1.0 / self.settings.state_rate_hz
        while True:
            try:
                state = self._handler.current_state()
            except Exception:
                log.exception("agent failed to report its state")
                state = None
            if state is not None:
                await self._try_send(state)
            await self._clock.sleep(period_s)

    async def _send_heartbeats(self) -> None:
        while True:
            await self._clock.sleep(self.settings.heartbeat_interval_s)
            await self._try_send(Heartbeat())

    async def _try_send(self, message: BaseModel) -> bool:
        ws = self._ws
        if ws is None:
            return False
        text = encode_message(message)
        try:
            async with self._send_lock:
                await ws.send(text)
        except ConnectionClosed:
            return False
        return True
