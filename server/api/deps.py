"""Request dependencies as ``Annotated`` aliases: the dispatcher and the caller's role.

``ViewerDep`` admits viewer, staff and admin credentials (reading the fleet),
``StaffDep`` staff and admin, ``AdminDep`` admin only; a credential is a machine
token or a person's session bearer (``server.security``). Without a
valid token they raise ``Unauthenticated``, for the wrong role ``Forbidden``;
``server.api.errors`` answers those 401 and 403 like every other domain error.
Each credential's requests are rate limited (``server.api.limits``), and so are
the refused credentials one client address presents: both answer 429 with
``Retry-After``; a sign-in through the dashboard counts against the browser's
address (``client_address``). ``MetricsReaderDep`` admits an admin token or the metrics token.
Database sessions are opened by the services (``Database.read`` / ``write``),
which own their transactions, so routes take no session.
"""

from __future__ import annotations

import hmac
import ipaddress
from collections.abc import Awaitable, Callable
from typing import Annotated

from fastapi import Depends, HTTPException, Request, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from server.api.limits import RequestLimits, retry_after
from server.domain.errors import Unauthenticated
from server.security import Principal, Role, require_role
from server.services.dispatcher import Dispatcher

_bearer = HTTPBearer(
    auto_error=False,
    description="a person's session bearer from `POST /api/v1/auth/login`, "
    "or a machine token from `towfleet tokens create`",
)
BearerDep = Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]


def get_dispatcher_of(request: Request) -> Dispatcher:
    return request.app.state.dispatcher  # type: ignore[no-any-return]


async def get_dispatcher(request: Request) -> Dispatcher:
    # async: a plain ``def`` dependency would cost a thread-pool hop on every request
    return get_dispatcher_of(request)


DispatcherDep = Annotated[Dispatcher, Depends(get_dispatcher)]


RoleCheck = Callable[[Request, HTTPAuthorizationCredentials | None], Awaitable[Principal]]


def _too_many(wait_s: float, reason: str) -> HTTPException:
    after = retry_after(wait_s)
    return HTTPException(
        status.HTTP_429_TOO_MANY_REQUESTS,
        f"{reason}; retry after {after} s",
        headers={"Retry-After": after},
    )


def direct_address(request: Request) -> str:
    return request.client.host if request.client else "unknown"


async def client_address(request: Request, credentials: HTTPAuthorizationCredentials | None) -> str:
    """The address refused sign-ins count against: the connection's, or, when the
    request carries a credential listed in ``TOWFLEET_TRUSTED_PROXY_TOKENS`` (the
    dashboard's), the browser address it forwards in ``X-Forwarded-For`` (the last
    entry: the one that proxy wrote). Anyone else's header is ignored."""
    direct = direct_address(request)
    forwarded = request.headers.get("x-forwarded-for")
    dispatcher = get_dispatcher_of(request)
    trusted = dispatcher.settings.trusted_proxy_tokens
    if forwarded is None or credentials is None or not trusted:
        return direct
    try:
        principal = await dispatcher.authenticate(credentials.credentials)
    except Unauthenticated:
        return direct
    if principal.token_id not in trusted:
        return direct
    try:
        return str(ipaddress.ip_address(forwarded.rsplit(",", 1)[-1].strip()))
    except ValueError:
        return direct  # the proxy sent no address it knew; count against the proxy


def count_refusal(request: Request, address: str | None = None) -> None:
    """Count a refused credential (a token or a sign-in) against its client address."""
    limits: RequestLimits = request.app.state.limits
    address = address or direct_address(request)
    if (wait := limits.auth_failures.take(address)) > 0:
        raise _too_many(wait, f"too many refused credentials from {address}")


async def authenticate(request: Request, token: str | None) -> Principal:
    """The caller's principal, within the limits on refused credentials and on requests."""
    limits: RequestLimits = request.app.state.limits
    try:
        principal = await get_dispatcher_of(request).authenticate(token)
    except Unauthenticated:
        # Counted after the lookup, so a valid token is never refused for what others
        # sent from the same address (a ward's shared NAT, a proxy).
        address = direct_address(request)
        if (wait := limits.auth_failures.take(address)) > 0:
            raise _too_many(wait, f"too many refused credentials from {address}") from None
        raise
    if (wait := limits.per_credential.take(principal.token_id)) > 0:
        per_s = limits.per_credential.rate_per_s
        raise _too_many(wait, f"this credential is over its {per_s:g} requests per second")
    return principal


def _requiring(*roles: Role) -> RoleCheck:
    # One flat dependency per role (not principal -> dispatcher -> bearer): FastAPI's
    # dependency solving is a measurable share of a ride request.
    async def dependency(request: Request, credentials: BearerDep) -> Principal:
        token = credentials.credentials if credentials else None
        return require_role(await authenticate(request, token), *roles)

    return dependency


async def _metrics_reader(request: Request, credentials: BearerDep) -> None:
    """The metrics token (no database lookup, for a scraper every few seconds) or admin."""
    token = credentials.credentials if credentials else None
    expected = get_dispatcher_of(request).settings.metrics_token
    if (
        token
        and expected
        and hmac.compare_digest(token.encode(), expected.get_secret_value().encode())
    ):
        return
    require_role(await authenticate(request, token), "admin")


ViewerDep = Annotated[Principal, Depends(_requiring("viewer"))]
StaffDep = Annotated[Principal, Depends(_requiring("staff"))]
AdminDep = Annotated[Principal, Depends(_requiring("admin"))]
MetricsReaderDep = Depends(_metrics_reader)

__all__ = ["AdminDep", "DispatcherDep", "MetricsReaderDep", "StaffDep", "ViewerDep"]
