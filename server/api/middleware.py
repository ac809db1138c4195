"""Pure ASGI middleware: request bodies read whole within bounds, Prometheus request metrics.

Written against the raw ASGI interface (not ``BaseHTTPMiddleware``) because they
sit on every request and must cost microseconds.
"""

from __future__ import annotations

import asyncio
import json
import time
from collections.abc import Sequence

from starlette.types import ASGIApp, Message, Receive, Scope, Send

from server.services.metrics import Metrics


def error_response(
    status: int, reason: str, extra: Sequence[tuple[bytes, bytes]] = ()
) -> tuple[Message, Message]:
    """The ``http.response.start`` and ``body`` messages of a JSON error (``ErrorPublic``)."""
    body = json.dumps({"detail": reason, "message": reason}).encode()
    headers = [
        (b"content-type", b"application/json"),
        (b"content-length", str(len(body)).encode()),
        *extra,
    ]
    start: Message = {"type": "http.response.start", "status": status, "headers": headers}
    return start, {"type": "http.response.body", "body": body}


class _BodyRefused(Exception):
    def __init__(self, status: int, reason: str) -> None:
        super().__init__(reason)
        self.status = status
        self.reason = reason


DRAIN_BYTES = 1 << 20  # [bytes] of a refused body read and dropped before answering


class BodyReader:
    """Read each request body whole before the app sees it: at most ``max_bytes``
    (413), within ``timeout_s`` (408); after either, the connection is closed.

    Reading here, not while the app parses, is what makes the limit hold for chunked
    bodies too: an error raised inside the app's ``receive`` would reach FastAPI's
    body parser, which answers any exception with a 400. A client that sends one
    byte of a promised hundred holds its connection for ``timeout_s`` at most.
    The rest of a body over the limit is read and dropped (up to ``DRAIN_BYTES``,
    within the same time) before the 413: closing a socket with unread data resets
    it, and the client, still sending, would never see the answer.
    """

    def __init__(self, app: ASGIApp, *, max_bytes: int, timeout_s: float) -> None:
        self.app = app
        self.max_bytes = max_bytes
        self.timeout_s = timeout_s

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        try:
            async with asyncio.timeout(self.timeout_s):
                body = await self._read(receive, self._declared_length(scope))
        except _BodyRefused as refused:
            await self._refuse(send, refused.status, refused.reason)
            return
        except TimeoutError:
            reason = f"request body not received within {self.timeout_s:g} s"
            await self._refuse(send, 408, reason)
            return
        if body is None:
            await self._refuse(send, 413, f"request body larger than {self.max_bytes} bytes")
            return
        await self.app(scope, _replay(body, receive), send)

    def _declared_length(self, scope: Scope) -> int | None:
        for name, value in scope["headers"]:
            if name == b"content-length":
                if not value.isdigit() or int(value) > self.max_bytes + DRAIN_BYTES:
                    raise _BodyRefused(413, f"request body larger than {self.max_bytes} bytes")
                return int(value)
        return None

    async def _read(self, receive: Receive, declared: int | None) -> bytes | None:
        """The body; None for one over ``max_bytes``, read to its end or ``DRAIN_BYTES``."""
        chunks: list[bytes] = []
        seen = 0
        too_long = declared is not None and declared > self.max_bytes
        while True:
            message = await receive()
            if message["type"] != "http.request":
                raise _BodyRefused(400, "the client went away before sending its body")
            chunk = message.get("body", b"")
            seen += len(chunk)
            too_long = too_long or seen > self.max_bytes
            if seen > self.max_bytes + DRAIN_BYTES:
                break
            if not too_long:
                chunks.append(chunk)
            if not message.get("more_body", False):
                break
        return None if too_long else b"".join(chunks)

    async def _refuse(self, send: Send, status: int, reason: str) -> None:
        # What is left of the request is not read: the connection closes after the answer.
        start, body = error_response(status, reason, [(b"connection", b"close")])
        await send(start)
        await send(body)


def _replay(body: bytes, receive: Receive) -> Receive:
    """A ``receive`` that gives the body read once, then whatever the client sends next."""
    pending: list[Message] = [{"type": "http.request", "body": body, "more_body": False}]

    async def replayed() -> Message:
        return pending.pop() if pending else await receive()

    return replayed


class RequestMetrics:
    """Count requests and time them per handler (``create_ride``), never per raw path."""

    def __init__(self, app: ASGIApp, *, metrics: Metrics) -> None:
        self.app = app
        self.metrics = metrics

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return
        start = time.perf_counter()
        code = 500

        async def recording_send(message: Message) -> None:
            nonlocal code
            if message["type"] == "http.response.start":
                code = int(message["status"])
            await send(message)

        try:
            await self.app(scope, receive, recording_send)
        finally:
            self.metrics.observe_request(
                scope["method"], _route_of(scope), code, time.perf_counter() - start
            )


def _route_of(scope: Scope) -> str:
    """The matched route's handler name: bounded label values, one per endpoint."""
    name = getattr(scope.get("route"), "name", None)
    return name if isinstance(name, str) else "unmatched"


# JSON answers need nothing from a browser: no scripts, no frames, no forms.
API_CSP = "default-src 'none'; frame-ancestors 'none'; base-uri 'none'; form-action 'none'"
SECURITY_HEADERS: tuple[tuple[bytes, bytes], ...] = (
    (b"x-content-type-options", b"nosniff"),
    (b"x-frame-options", b"DENY"),
    (b"referrer-policy", b"no-referrer"),
    (b"content-security-policy", API_CSP.encode()),
)


class SecurityHeaders:
    """Add the browser-hardening headers to every HTTP answer that has not set its own
    (``/docs`` sets a Content-Security-Policy that lets its own script run)."""

    def __init__(self, app: ASGIApp) -> None:
        self.app = app

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def send_with_headers(message: Message) -> None:
            if message["type"] == "http.response.start":
                headers = list(message.get("headers", ()))
                present = {name.lower() for name, _ in headers}
                headers += [(n, v) for n, v in SECURITY_HEADERS if n not in present]
                message = {**message, "headers": headers}
            await send(message)

        await self.app(scope, receive, send_with_headers)
