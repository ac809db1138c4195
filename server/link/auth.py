"""Who may open a robot's link: an agent token issued for that very robot."""

from __future__ import annotations

import logging
from collections.abc import Callable
from contextlib import AbstractAsyncContextManager
from typing import Any

from server.domain.errors import Unauthenticated
from server.link.errors import (
    CLOSE_FORBIDDEN,
    CLOSE_INTERNAL_ERROR,
    CLOSE_UNAUTHENTICATED,
    LinkRefused,
)
from server.security import Principal, authenticate_token

SessionFactory = Callable[[], AbstractAsyncContextManager[Any]]
log = logging.getLogger("towfleet.link")


def bearer_token(authorization: str | None, query_token: str | None) -> str | None:
    """The token from ``Authorization: Bearer T``, else from ``?token=T``."""
    if authorization:
        scheme, _, value = authorization.partition(" ")
        return value.strip() or None if scheme.lower() == "bearer" else None
    return query_token or None


async def authenticate_agent(
    session_factory: SessionFactory, token: str | None, robot_id: str
) -> Principal:
    """The token's principal if it is an agent token of ``robot_id``; else ``LinkRefused``."""
    try:
        async with session_factory() as session:
            principal = await authenticate_token(session, token)
    except Unauthenticated as exc:
        raise LinkRefused(CLOSE_UNAUTHENTICATED, exc.reason) from None
    except Exception:
        log.exception("agent link of robot %s: token check failed", robot_id)
        raise LinkRefused(CLOSE_INTERNAL_ERROR, "token check unavailable; retry later") from None
    if principal.role != "agent":
        raise LinkRefused(
            CLOSE_FORBIDDEN, f"the agent link needs an agent token, not a {principal.role} token"
        )
    if principal.robot_id != robot_id:
        raise LinkRefused(
            CLOSE_FORBIDDEN, f"this token is for robot {principal.robot_id!r}, not {robot_id!r}"
        )
    return principal
