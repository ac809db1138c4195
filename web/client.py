"""A small async client of the dispatcher's public API, and the loop that keeps a
``FleetView`` current through dispatcher restarts.

Errors::

    DispatcherError             anything the dashboard shows as a one-line reason
    ├── DispatcherUnreachable   connection refused, DNS, timeout
    └── ApiError                the dispatcher answered 4xx/5xx (status, reason,
                                Retry-After of a 429)

The client holds one read credential (``token``: the shared scene's snapshots and
event stream); every call that changes the fleet names the person's own ``bearer``,
so the dispatcher checks, and its audit log records, the person who clicked.
"""

from __future__ import annotations

import asyncio
import json
import logging
import random
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any
from urllib.parse import quote, urlsplit, urlunsplit

import httpx
import websockets
from pydantic import TypeAdapter, ValidationError
from websockets.asyncio.client import ClientConnection, connect

from protocol.errors import TowFleetError
from protocol.hospital_map import HospitalMap, MapError, parse_map
from web.fleet_view import FleetView
from web.models import (
    Handoff,
    RideInfo,
    RideRequest,
    RobotAction,
    RobotInfo,
    RoutePreview,
    SignedIn,
)

log = logging.getLogger(__name__)

API_PREFIX = "/api/v1"
MAX_EVENT_BYTES = 8 * 1024 * 1024  # telemetry carries two small JPEGs
SIGNED_OUT_POLL_S = 0.25  # [s] how soon the view goes live after the first sign-in
_ROBOTS = TypeAdapter(list[RobotInfo])
_RIDES = TypeAdapter(list[RideInfo])


class DispatcherError(TowFleetError):
    """A failure talking to the dispatcher, with a reason a person can act on."""

    def __init__(self, reason: str) -> None:
        super().__init__(reason)
        self.reason = reason


class DispatcherUnreachable(DispatcherError):
    """No answer: the dispatcher is down, restarting, or the URL is wrong."""


class ApiError(DispatcherError):
    """The dispatcher answered with an error status."""

    def __init__(
        self, status_code: int, reason: str, *, retry_after_s: float | None = None
    ) -> None:
        super().__init__(f"HTTP {status_code}: {reason}")
        self.status_code = status_code
        self.detail = reason
        self.retry_after_s = retry_after_s


def error_reason(body: Any) -> str:
    """The human part of an error body: the dispatcher's one-line ``message``, else
    FastAPI's ``detail`` string, or its validation-error list joined as ``field: message``."""
    if isinstance(body, dict) and isinstance(body.get("message"), str) and body["message"]:
        return str(body["message"])
    detail = body.get("detail", body) if isinstance(body, dict) else body
    if isinstance(detail, list):
        parts = []
        for err in detail:
            if isinstance(err, dict):
                loc = [str(p) for p in err.get("loc", []) if p not in ("body", "query", "path")]
                parts.append(f"{'.'.join(loc) or 'request'}: {err.get('msg', err)}")
            else:
                parts.append(str(err))
        return "; ".join(parts) or "invalid request"
    if isinstance(detail, dict):
        return str(detail.get("message") or detail.get("reason") or json.dumps(detail))
    return str(detail)


def _retry_after_s(resp: httpx.Response) -> float | None:
    try:
        return float(resp.headers["Retry-After"])
    except (KeyError, ValueError):
        return None


class DispatcherClient:
    """REST calls of ``/api/v1``. ``token`` (kept as ``read_token``) reads: snapshots,
    the event stream; every change takes the caller's ``bearer``."""

    def __init__(
        self,
        api_url: str,
        *,
        token: str | None,
        timeout_s: float = 5.0,
        transport: httpx.AsyncBaseTransport | None = None,
    ) -> None:
        parts = urlsplit(api_url)
        if parts.scheme not in ("http", "https") or not parts.netloc:
            raise ValueError(f"api_url must be http(s)://host[:port], got {api_url!r}")
        self.api_url = api_url.rstrip("/")
        # reads only, never sent with a change (named so a change cannot pick it up
        # by mistake: with no viewer token it is a signed-in person's, borrowed)
        self.read_token = token
        self._http = httpx.AsyncClient(
            base_url=self.api_url + API_PREFIX, timeout=timeout_s, transport=transport
        )

    async def aclose(self) -> None:
        await self._http.aclose()

    async def __aenter__(self) -> DispatcherClient:
        return self

    async def __aexit__(self, *exc: object) -> None:
        await self.aclose()

    def events_url(self) -> str:
        """``ws(s)://host/api/v1/events?token=...`` (browsers cannot set WS headers,
        so the stream takes the token in the query)."""
        parts = urlsplit(self.api_url)
        scheme = "wss" if parts.scheme == "https" else "ws"
        token = self.read_token
        query = f"token={quote(token, safe='')}" if token else ""
        return urlunsplit((scheme, parts.netloc, parts.path + API_PREFIX + "/events", query, ""))

    async def _request(
        self,
        method: str,
        path: str,
        *,
        token: str | None,
        forwarded_for: str | None = None,
        **kwargs: Any,
    ) -> Any:
        headers = {"Authorization": f"Bearer {token}"} if token else {}
        if forwarded_for:
            headers["X-Forwarded-For"] = forwarded_for
        try:
            resp = await self._http.request(method, path, headers=headers, **kwargs)
        except httpx.TimeoutException:
            raise DispatcherUnreachable(f"the dispatcher at {self.api_url} timed out") from None
        except httpx.TransportError as exc:
            raise DispatcherUnreachable(
                f"cannot reach the dispatcher at {self.api_url}: {exc or type(exc).__name__}"
            ) from None
        try:
            body = resp.json() if resp.content else None
        except json.JSONDecodeError:
            body = resp.text
        if resp.status_code >= 400:
            reason = error_reason(body) or resp.reason_phrase
            raise ApiError(resp.status_code, reason, retry_after_s=_retry_after_s(resp))
        return body

    async def login(
        self,
        username: str,
        password: str,
        *,
        proxy_token: str | None = None,
        browser_address: str | None = None,
    ) -> SignedIn:
        """A person's own bearer; ``ApiError`` 401 for a wrong name or password, 429
        (with ``retry_after_s``) while the account is locked. With the dashboard's own
        credential as ``proxy_token``, ``browser_address`` is sent as X-Forwarded-For:
        a dispatcher that trusts that credential counts refusals per browser."""
        body = await self._request(
            "POST",
            "/auth/login",
            token=proxy_token if browser_address else None,
            forwarded_for=browser_address if proxy_token else None,
            json={"username": username, "password": password},
        )
        return _parse(TypeAdapter(SignedIn), body, "POST /auth/login")

    async def create_handoff(self, token: str) -> Handoff:
        """Register a tab's OpenID Connect sign-in (``ApiError`` 404: none configured)."""
        body = await self._request("POST", "/auth/oidc/handoffs", token=token)
        return _parse(TypeAdapter(Handoff), body, "POST /auth/oidc/handoffs")

    async def claim_handoff(self, nonce: str, token: str) -> SignedIn | None:
        """The person's session once they signed in, None while pending; ``ApiError``
        401/403 if they were refused, 404 once the handoff expired."""
        body = await self._request(
            "POST", f"/auth/oidc/handoffs/{quote(nonce, safe='')}/claim", token=token
        )
        session = body.get("session") if isinstance(body, dict) else None
        if session is None:
            return None
        return _parse(TypeAdapter(SignedIn), session, "POST /auth/oidc/handoffs/.../claim")

    async def logout(self, bearer: str) -> None:
        """Revoke a person's bearer (signing out, idle, the browser tab closed)."""
        await self._request("POST", "/auth/logout", token=bearer)

    async def read_role(self, token: str) -> str | None:
        """The role a credential has (``GET /auth/me``)."""
        body = await self._request("GET", "/auth/me", token=token)
        role = body.get("role") if isinstance(body, dict) else None
        return role if isinstance(role, str) else None

    async def read_map(self) -> HospitalMap:
        body = await self._request("GET", "/map", token=self.read_token)
        try:
            return parse_map(body, source=f"{self.api_url}{API_PREFIX}/map")
        except MapError as exc:
            raise DispatcherError(str(exc)) from None

    async def read_robots(self) -> list[RobotInfo]:
        body = await self._request("GET", "/robots", token=self.read_token)
        items = body.get("items", body) if isinstance(body, dict) else body
        return _parse(_ROBOTS, items, "GET /robots")

    async def read_rides(self, *, limit: int = 100, status: str | None = None) -> list[RideInfo]:
        params: dict[str, Any] = {"limit": limit}
        if status:
            params["status"] = status
        body = await self._request("GET", "/rides", token=self.read_token, params=params)
        items = body.get("items", []) if isinstance(body, dict) else body
        return _parse(_RIDES, items, "GET /rides")

    async def create_ride(self, request: RideRequest, *, bearer: str) -> RideInfo:
        body = await self._request(
            "POST", "/rides", token=bearer, json=request.model_dump(exclude_none=True)
        )
        return _parse(TypeAdapter(RideInfo), body, "POST /rides")

    async def preview_route(
        self, pickup: str, destination: str, *, bearer: str | None = None
    ) -> RoutePreview:
        """The towing route between two stations (422 with the reason if there is none)."""
        params = {"from": pickup, "to": destination, "mode": "towing"}
        token = bearer or self.read_token
        body = await self._request("GET", "/routes/preview", token=token, params=params)
        return _parse(TypeAdapter(RoutePreview), body, "GET /routes/preview")

    async def command_robot(self, robot_id: str, action: RobotAction, *, bearer: str) -> Any:
        """Staff may stop a robot (pause, estop); restarting it is admin's (the
        dispatcher's 403 says so)."""
        path = f"/robots/{quote(robot_id, safe='')}/{action}"
        return await self._request("POST", path, token=bearer)

    async def cancel_ride(self, ride_id: str, *, bearer: str) -> RideInfo:
        """Cancel a ride that is not towing yet; a 409 carries the dispatcher's reason."""
        body = await self._request("POST", f"/rides/{quote(ride_id, safe='')}/cancel", token=bearer)
        return _parse(TypeAdapter(RideInfo), body, "POST /rides/{id}/cancel")

    async def retry_docking(self, ride_id: str, *, bearer: str) -> RideInfo:
        """The chair a robot reported out of reach was moved: have it measure again
        (staff); a 409 carries the dispatcher's reason when nothing waits."""
        body = await self._request(
            "POST", f"/rides/{quote(ride_id, safe='')}/retry-docking", token=bearer
        )
        return _parse(TypeAdapter(RideInfo), body, "POST /rides/{id}/retry-docking")


def _parse(adapter: TypeAdapter[Any], body: Any, what: str) -> Any:
    try:
        return adapter.validate_python(body)
    except ValidationError as exc:
        err = exc.errors()[0]
        where = ".".join(str(p) for p in err["loc"])
        raise DispatcherError(f"{what}: unexpected answer at {where}: {err['msg']}") from None


@dataclass
class Backoff:
    """Exponential reconnect delay: d_k = min(max_s, initial_s * factor^k), each
    stretched by a random factor in [1 - jitter, 1 + jitter] so that many dashboards
    do not hammer a restarting dispatcher in lockstep."""

    initial_s: float = 0.25
    factor: float = 2.0
    max_s: float = 8.0
    jitter: float = 0.2
    attempt: int = 0

    def next_delay_s(self, rng: random.Random | None = None) -> float:
        base = min(self.max_s, self.initial_s * self.factor**self.attempt)
        self.attempt += 1
        spread = (rng or random).uniform(1.0 - self.jitter, 1.0 + self.jitter)
        return base * spread

    def reset(self) -> None:
        self.attempt = 0


class FleetSync:
    """Keeps a ``FleetView`` in step with the dispatcher, reconnecting by itself.

    One session: open the event stream, fetch the map and the robot and ride
    snapshots, then apply events as they come, refetching the snapshots every
    ``snapshot_every_s`` and whenever the stream shows a gap. When the stream drops
    (the dispatcher restarts), wait ``Backoff`` and start a new session.

    ``token_source``, when given, picks the credential of each session (a signed-in
    person's bearer: the dashboard holds none of its own); while it gives None the
    view waits "signed out". ``drop_token`` ends the session that reads with a
    bearer just revoked, and the next one starts at once with another.
    """

    def __init__(
        self,
        client: DispatcherClient,
        view: FleetView,
        *,
        backoff: Backoff | None = None,
        snapshot_every_s: float = 10.0,
        clock: Callable[[], float] = time.monotonic,
        token_source: Callable[[], str | None] | None = None,
    ) -> None:
        self.client = client
        self.view = view
        self.backoff = backoff or Backoff()
        self.snapshot_every_s = snapshot_every_s
        self.clock = clock
        self.token_source = token_source
        self.sessions = 0
        self._last_snapshot_s = -float("inf")
        self._loop: asyncio.AbstractEventLoop | None = None
        self._current: asyncio.Task[None] | None = None

    async def run(self) -> None:
        """Run until cancelled."""
        self._loop = asyncio.get_running_loop()
        while True:
            if self.token_source is not None:
                self.client.read_token = self.token_source()
                if self.client.read_token is None:
                    self._mark_signed_out()
                    await asyncio.sleep(SIGNED_OUT_POLL_S)
                    continue
            self._current = asyncio.create_task(self._guarded_session())
            try:
                await asyncio.wait({self._current})
            finally:
                self._current.cancel()  # a no-op unless run itself is cancelled
            if not self._current.cancelled():
                await asyncio.sleep(self.backoff.next_delay_s())

    def drop_token(self, token: str) -> None:
        """Thread-safe: if the current session reads with ``token``, end it now."""
        current, loop = self._current, self._loop
        if self.client.read_token == token and current is not None and loop is not None:
            loop.call_soon_threadsafe(current.cancel)

    async def _guarded_session(self) -> None:
        try:
            await self._session()
        except (DispatcherError, OSError, websockets.WebSocketException) as exc:
            self._mark_down(exc)
        except TimeoutError:
            self._mark_down(DispatcherUnreachable("timed out opening the event stream"))
        except Exception as exc:  # a bug must reach the log, and the link must retry
            log.exception("dispatcher sync failed")
            self._mark_down(DispatcherError(f"internal error: {exc!r}"))

    def _mark_signed_out(self) -> None:
        link = self.view.link
        if link.state != "signed out":
            link.state = "signed out"
            link.detail = "sign in to see the fleet live"
            link.attempts = 0

    def _mark_down(self, exc: BaseException) -> None:
        reason = exc.reason if isinstance(exc, DispatcherError) else _describe(exc)
        link = self.view.link
        link.state = "reconnecting"
        link.detail = reason
        link.attempts += 1
        log.info("dispatcher link down: %s", reason)

    async def _session(self) -> None:
        async with connect(
            self.client.events_url(), open_timeout=5, ping_interval=10, max_size=MAX_EVENT_BYTES
        ) as ws:
            self.view.start_stream()
            await self.resync(with_map=True)
            self.sessions += 1
            self.backoff.reset()
            self.view.link.state = "live"
            self.view.link.detail = self.client.api_url
            self.view.link.attempts = 0
            await self._pump(ws)
        raise DispatcherUnreachable("the dispatcher closed the event stream")

    async def resync(self, *, with_map: bool = False) -> None:
        """Refetch the REST snapshots (and the map) into the view."""
        if with_map or self.view.map is None:
            self.view.set_map(await self.client.read_map())
        robots = await self.client.read_robots()
        rides = await self.client.read_rides()
        self.view.load_robots(robots, now_s=self.clock())
        self.view.load_rides(rides)
        self.view.gap_detected = False
        self._last_snapshot_s = self.clock()

    async def _pump(self, ws: ClientConnection) -> None:
        while True:
            wait_s = max(0.05, self._last_snapshot_s + self.snapshot_every_s - self.clock())
            try:
                raw = await asyncio.wait_for(ws.recv(), timeout=wait_s)
            except TimeoutError:
                raw = None
            if raw is not None:
                self._apply(raw)
            due = self.clock() - self._last_snapshot_s >= self.snapshot_every_s
            if due or self.view.gap_detected:
                await self.resync()

    def _apply(self, raw: str | bytes) -> None:
        try:
            message = json.loads(raw)
        except (json.JSONDecodeError, UnicodeDecodeError):
            self.view.rejected.append("event: not JSON")
            return
        if not isinstance(message, dict):
            self.view.rejected.append("event: not a JSON object")
            return
        self.view.apply_event(message, now_s=self.clock())


def _describe(exc: BaseException) -> str:
    if isinstance(exc, websockets.InvalidStatus):
        code = exc.response.status_code
        hint = " (check the token)" if code in (401, 403) else ""
        return f"the event stream was refused with HTTP {code}{hint}"
    if isinstance(exc, websockets.ConnectionClosed):
        return "the dispatcher closed the event stream"
    return f"cannot reach the dispatcher: {exc or type(exc).__name__}"
