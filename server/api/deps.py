"""Request dependencies as ``Annotated`` aliases: the dispatcher and the caller's role.

``StaffDep`` admits staff and admin tokens, ``AdminDep`` admin only. Without a
valid token they raise ``Unauthenticated``, for the wrong role ``Forbidden``;
``server.api.errors`` answers those 401 and 403 like every other domain error.
Database sessions are opened by the services (``Database.read`` / ``write``),
which own their transactions, so routes take no session.
"""

from __future__ import annotations

from collections.abc import Awaitable, Callable
from typing import Annotated

from fastapi import Depends, Request
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer

from server.security import Principal, Role, require_role
from server.services.dispatcher import Dispatcher

_bearer = HTTPBearer(auto_error=False, description="a token from `towfleet tokens create`")
BearerDep = Annotated[HTTPAuthorizationCredentials | None, Depends(_bearer)]


def get_dispatcher_of(request: Request) -> Dispatcher:
    return request.app.state.dispatcher  # type: ignore[no-any-return]


async def get_dispatcher(request: Request) -> Dispatcher:
    # async: a plain ``def`` dependency would cost a thread-pool hop on every request
    return get_dispatcher_of(request)


DispatcherDep = Annotated[Dispatcher, Depends(get_dispatcher)]


RoleCheck = Callable[[Request, HTTPAuthorizationCredentials | None], Awaitable[Principal]]


def _requiring(*roles: Role) -> RoleCheck:
    # One flat dependency per role (not principal -> dispatcher -> bearer): FastAPI's
    # dependency solving is a measurable share of a ride request.
    async def dependency(request: Request, credentials: BearerDep) -> Principal:
        token = credentials.credentials if credentials else None
        principal = await get_dispatcher_of(request).authenticate(token)
        return require_role(principal, *roles)

    return dependency


StaffDep = Annotated[Principal, Depends(_requiring("staff"))]
AdminDep = Annotated[Principal, Depends(_requiring("admin"))]

__all__ = ["AdminDep", "DispatcherDep", "StaffDep"]
