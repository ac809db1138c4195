"""Who sits at one browser tab: signed out, or signed in with their own bearer.

Each viser client (a browser tab) has one ``ClientSession``. Signed out it holds
nothing; signed in it holds the person's bearer from ``POST /api/v1/auth/login``,
which every action of that tab carries, so the dispatcher checks the person's role
and writes ``user:NAME`` in the audit log. The dashboard process itself holds no
credential that changes the fleet.

A session ends (and its bearer is revoked) when the person signs out, closes the
tab, or leaves it alone for ``idle_timeout_s``; it also ends when the dispatcher's
own expiry of the bearer passes, or the dispatcher answers 401 (an admin disabled
the account). Activity is anything the person asks of the dispatcher: a ride, a
cancel, a robot command, choosing stations (which previews the route).
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Coroutine
from concurrent.futures import Future
from dataclasses import dataclass
from datetime import UTC, datetime
from typing import Any, Literal, TypeVar

from web.client import ApiError, DispatcherClient
from web.models import RideInfo, RideRequest, RobotAction, RoutePreview, SignedIn

IDLE_TIMEOUT_S = 15 * 60.0  # [s] a shared ward workstation left alone drops its controls
T = TypeVar("T")

EndReason = Literal["signed out", "idle", "expired", "revoked", "closed"]
END_MESSAGES: dict[EndReason, str] = {
    "signed out": "Signed out.",
    "idle": "Signed out after {minutes} without activity.",
    "expired": "Your sign-in expired; sign in again.",
    "revoked": "The dispatcher no longer accepts your sign-in; sign in again.",
    "closed": "The browser tab was closed.",
}


def end_message(reason: EndReason, *, idle_timeout_s: float) -> str:
    minutes = idle_timeout_s / 60.0
    text = f"{minutes:.0f} min" if minutes >= 1 else f"{idle_timeout_s:.0f} s"
    return END_MESSAGES[reason].format(minutes=text)


@dataclass(frozen=True)
class SessionEnded:
    """What ``ClientSession.end`` returns: the bearer to revoke and why."""

    username: str
    bearer: str
    reason: EndReason


class ClientSession:
    """One browser tab's sign-in state; thread-safe (viser calls back on its worker
    threads, the render loop checks the time-outs on viser's loop)."""

    def __init__(self, *, idle_timeout_s: float = IDLE_TIMEOUT_S) -> None:
        if idle_timeout_s <= 0:
            raise ValueError(f"idle_timeout_s must be positive, got {idle_timeout_s}")
        self.idle_timeout_s = idle_timeout_s
        self._lock = threading.Lock()
        self._signed_in: SignedIn | None = None
        self._last_activity_s = 0.0

    @property
    def signed_in(self) -> SignedIn | None:
        return self._signed_in

    @property
    def bearer(self) -> str | None:
        signed_in = self._signed_in
        return signed_in.access_token if signed_in is not None else None

    def start(self, signed_in: SignedIn, *, now_s: float) -> SessionEnded | None:
        """Sign a person in; returns the previous person's session, if any, to revoke."""
        with self._lock:
            previous = self._end_locked("signed out")
            self._signed_in = signed_in
            self._last_activity_s = now_s
        return previous

    def touch(self, *, now_s: float) -> None:
        with self._lock:
            self._last_activity_s = max(self._last_activity_s, now_s)

    def idle_s(self, *, now_s: float) -> float:
        return max(0.0, now_s - self._last_activity_s)

    def due_end(self, *, now_s: float, now: datetime | None = None) -> EndReason | None:
        """Why this session must end now (idle, or the bearer's expiry), else None."""
        signed_in = self._signed_in
        if signed_in is None:
            return None
        if now_s - self._last_activity_s >= self.idle_timeout_s:
            return "idle"
        expires = signed_in.expires_at
        if expires is not None:
            expires = expires if expires.tzinfo else expires.replace(tzinfo=UTC)
            if (now or datetime.now(UTC)) >= expires:
                return "expired"
        return None

    def end(self, reason: EndReason, *, bearer: str | None = None) -> SessionEnded | None:
        """Sign out; None if nobody was signed in (or, with ``bearer``, if that
        bearer's session already ended: a late 401 must not end a newer sign-in)."""
        with self._lock:
            if bearer is not None and self.bearer != bearer:
                return None
            return self._end_locked(reason)

    def _end_locked(self, reason: EndReason) -> SessionEnded | None:
        signed_in, self._signed_in = self._signed_in, None
        if signed_in is None:
            return None
        return SessionEnded(signed_in.username, signed_in.access_token, reason)


class SessionActions:
    """``FleetActions`` that carry one person's bearer. ``run`` executes a coroutine
    on the dashboard's loop (and raises ``DispatcherError``); a 401 ends the session
    through ``on_revoked``; every call counts as activity."""

    def __init__(
        self,
        client: DispatcherClient,
        bearer: str,
        *,
        run: Callable[[Coroutine[Any, Any, Any]], Any],
        submit: Callable[[Coroutine[Any, Any, Any]], Future[Any]],
        touch: Callable[[], None],
        on_revoked: Callable[[str], None],
        on_ride: Callable[[RideInfo], None],
    ) -> None:
        self.client = client
        self.bearer = bearer
        self._run = run
        self._submit = submit
        self._touch = touch
        self._on_revoked = on_revoked
        self._on_ride = on_ride

    def _call(self, coro: Coroutine[Any, Any, T]) -> T:
        self._touch()
        try:
            result: T = self._run(coro)
        except ApiError as exc:
            if exc.status_code == 401:
                self._on_revoked(self.bearer)
            raise
        return result

    def create_ride(self, request: RideRequest) -> RideInfo:
        async def create() -> RideInfo:  # on the loop, which alone writes the view
            ride = await self.client.create_ride(request, bearer=self.bearer)
            self._on_ride(ride)
            return ride

        return self._call(create())

    def cancel_ride(self, ride_id: str) -> RideInfo:
        async def cancel() -> RideInfo:
            ride = await self.client.cancel_ride(ride_id, bearer=self.bearer)
            self._on_ride(ride)
            return ride

        return self._call(cancel())

    def retry_docking(self, ride_id: str) -> RideInfo:
        async def retry() -> RideInfo:
            ride = await self.client.retry_docking(ride_id, bearer=self.bearer)
            self._on_ride(ride)
            return ride

        return self._call(retry())

    def command_robot(self, robot_id: str, action: RobotAction) -> None:
        self._call(self.client.command_robot(robot_id, action, bearer=self.bearer))

    def preview_route(self, pickup: str, destination: str) -> Future[RoutePreview]:
        """Non-blocking: dropdown callbacks may run on the loop's own thread."""
        self._touch()
        return self._submit(self.client.preview_route(pickup, destination, bearer=self.bearer))


__all__ = [
    "IDLE_TIMEOUT_S",
    "ClientSession",
    "EndReason",
    "SessionActions",
    "SessionEnded",
    "end_message",
]
