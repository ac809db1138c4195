"""Which WebSockets are admitted: an allowed Origin, and within the connection caps.

Browsers send ``Origin`` on every WebSocket handshake and no preflight, so a page
on any site could open the event stream with a token it holds; the stream admits
only the origins CORS allows and its own (same host). Agents and other programs
send no ``Origin`` and are admitted. A handshake refused here gets a plain HTTP
answer (403, 429 or 503) with the usual JSON error body, before any WebSocket exists.
"""

from __future__ import annotations

import hashlib
import json
from collections import Counter
from collections.abc import Sequence
from urllib.parse import urlsplit

from starlette.datastructures import Headers, QueryParams
from starlette.types import ASGIApp, Receive, Scope, Send

RETRY_AFTER_S = 5  # [s] when a connection cap is reached: long enough for one to close


def _origin(value: str) -> str:
    return value.strip().rstrip("/").lower()


def credential_key(scope: Scope, headers: Headers) -> str:
    """Who a connection counts against: its bearer token (hashed), else its address."""
    scheme, _, token = headers.get("authorization", "").partition(" ")
    if scheme.lower() != "bearer" or not token.strip():
        token = QueryParams(scope.get("query_string", b"")).get("token", "")
    if token.strip():
        return "token:" + hashlib.sha256(token.strip().encode()).hexdigest()
    client = scope.get("client")
    return f"address:{client[0] if client else 'unknown'}"


class WebSocketGuard:
    """Refuse WebSockets from other origins, and beyond ``max_total`` or ``max_per_credential``."""

    def __init__(
        self,
        app: ASGIApp,
        *,
        allowed_origins: Sequence[str],
        max_total: int,
        max_per_credential: int,
    ) -> None:
        self.app = app
        self.allowed_origins = frozenset(_origin(o) for o in allowed_origins)
        self.max_total = max_total
        self.max_per_credential = max_per_credential
        self.open: Counter[str] = Counter()

    async def __call__(self, scope: Scope, receive: Receive, send: Send) -> None:
        if scope["type"] != "websocket":
            await self.app(scope, receive, send)
            return
        headers = Headers(scope=scope)
        origin = headers.get("origin")
        if origin is not None and not self.origin_allowed(origin, headers.get("host", "")):
            reason = f"origin {origin!r} may not open this WebSocket; allowed: same host"
            await deny(scope, receive, send, 403, reason + self._listed())
            return
        key = credential_key(scope, headers)
        if self.open.total() >= self.max_total:
            reason = f"the dispatcher has its maximum of {self.max_total} WebSockets open"
            await deny(scope, receive, send, 503, reason, retry_after_s=RETRY_AFTER_S)
            return
        if self.open[key] >= self.max_per_credential:
            reason = (
                f"this credential has its maximum of {self.max_per_credential} WebSockets "
                "open; close one first"
            )
            await deny(scope, receive, send, 429, reason, retry_after_s=RETRY_AFTER_S)
            return
        self.open[key] += 1
        try:
            await self.app(scope, receive, send)
        finally:
            self.open[key] -= 1
            if self.open[key] <= 0:
                del self.open[key]

    def origin_allowed(self, origin: str, host: str) -> bool:
        """Same host as the request, or one of the configured CORS origins."""
        normal = _origin(origin)
        return normal in self.allowed_origins or (
            bool(host) and urlsplit(normal).netloc == host.strip().lower()
        )

    def _listed(self) -> str:
        return "".join(f", {o}" for o in sorted(self.allowed_origins))


async def deny(
    scope: Scope,
    receive: Receive,
    send: Send,
    status: int,
    reason: str,
    *,
    retry_after_s: int | None = None,
) -> None:
    """Answer a WebSocket handshake with an HTTP error (the denial-response extension)."""
    message = await receive()
    if message["type"] != "websocket.connect":
        return
    if "websocket.http.response" not in scope.get("extensions", {}):
        await send({"type": "websocket.close", "code": 1008, "reason": reason[:120]})
        return
    body = json.dumps({"detail": reason, "message": reason}).encode()
    headers = [(b"content-type", b"application/json"), (b"content-length", b"%d" % len(body))]
    if retry_after_s is not None:
        headers.append((b"retry-after", str(retry_after_s).encode()))
    await send({"type": "websocket.http.response.start", "status": status, "headers": headers})
    await send({"type": "websocket.http.response.body", "body": body})
