"""Bearer tokens and roles.

A token reads ``tft_<id>_<secret>``: the database row is found by the public
``id`` and the SHA-256 of the whole token is compared with ``hmac.compare_digest``,
so lookup time never depends on the secret. Only the hash is stored; the token is
shown once by ``towfleet tokens create``. The optional bootstrap admin token from
the settings is stored the same way under the id ``bootstrap``.

A person's session bearer (``server.accounts``, from ``POST /api/v1/auth/login``)
reads ``tfs_<id>_<secret>`` and is checked the same way against ``user_sessions``;
it carries the person's role and name, so audits say ``user:alice``.

Roles: ``viewer`` (reading the fleet, for shared displays), ``staff`` (rides,
reading the fleet), ``admin`` (everything staff may do, plus robots and
configuration), ``agent`` (its own robot's link only).
"""

from __future__ import annotations

import hashlib
import hmac
import re
import secrets
import time
from collections.abc import Callable, Collection
from dataclasses import dataclass
from datetime import datetime
from typing import Literal, get_args

from sqlalchemy import delete, select
from sqlalchemy.ext.asyncio import AsyncSession

from server.db.models import ApiToken, User, UserSession, utcnow
from server.domain.errors import Forbidden, InvalidRequest, Unauthenticated

Role = Literal["staff", "admin", "agent", "viewer"]
ROLES: tuple[Role, ...] = get_args(Role)
BOOTSTRAP_TOKEN_ID = "bootstrap"
MIN_BOOTSTRAP_LENGTH = 24  # [chars] a guessable bootstrap token would open the whole fleet
_TOKEN = re.compile(r"^tft_([a-z0-9]{12})_[A-Za-z0-9_-]{43}$")
_SESSION = re.compile(r"^tfs_([a-z0-9]{12})_[A-Za-z0-9_-]{43}$")
SESSION_PREFIX = "s-"  # a session's token_id; machine token ids never contain "-"
ROBOT_ID = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]{0,63}$")


@dataclass(frozen=True, slots=True)
class Principal:
    """Who is calling: the role, the robot (agents only), the credential's id, the person.

    ``username`` and ``expires_at`` are set for a person's session, None for tokens.
    """

    role: Role
    robot_id: str | None
    token_id: str
    username: str | None = None
    expires_at: datetime | None = None

    @property
    def actor(self) -> str:
        """How the audit log names this caller (never the token itself)."""
        if self.username is not None:
            return f"user:{self.username}"
        return f"{self.role}:{self.robot_id}" if self.role == "agent" else f"token:{self.token_id}"

    def expired(self, now: datetime) -> bool:
        return self.expires_at is not None and self.expires_at <= now


def hash_token(token: str) -> str:
    return hashlib.sha256(token.encode("utf-8")).hexdigest()


def generate_token() -> tuple[str, str]:
    """A new ``(token_id, token)``; 32 random bytes make the secret unguessable."""
    token_id = secrets.token_hex(6)
    return token_id, f"tft_{token_id}_{secrets.token_urlsafe(32)}"


async def create_token(
    session: AsyncSession, *, role: str, robot_id: str | None = None, label: str | None = None
) -> tuple[ApiToken, str]:
    """Store a new token's hash; return the row and the token (shown once, never stored)."""
    if role not in ROLES:
        raise InvalidRequest("role", f"unknown role {role!r}; use one of {', '.join(ROLES)}")
    if role == "agent" and not robot_id:
        raise InvalidRequest("robot", "an agent token needs --robot ID")
    if role != "agent" and robot_id:
        raise InvalidRequest("robot", f"a {role} token is not tied to a robot; drop --robot")
    if robot_id is not None and not ROBOT_ID.match(robot_id):
        raise InvalidRequest("robot", f"robot id {robot_id!r} must match {ROBOT_ID.pattern}")
    token_id, token = generate_token()
    row = ApiToken(id=token_id, token_hash=hash_token(token), role=role, robot_id=robot_id)
    row.label = label
    session.add(row)
    await session.flush()
    return row, token


async def store_bootstrap_token(session: AsyncSession, token: str | None) -> None:
    """Make the settings' bootstrap admin token valid (or remove it when unset)."""
    await session.execute(delete(ApiToken).where(ApiToken.id == BOOTSTRAP_TOKEN_ID))
    if token is None:
        return
    if len(token) < MIN_BOOTSTRAP_LENGTH:
        raise InvalidRequest(
            "TOWFLEET_BOOTSTRAP_ADMIN_TOKEN",
            f"the bootstrap admin token must be at least {MIN_BOOTSTRAP_LENGTH} characters",
        )
    session.add(
        ApiToken(
            id=BOOTSTRAP_TOKEN_ID, token_hash=hash_token(token), role="admin", label="bootstrap"
        )
    )


async def authenticate_token(session: AsyncSession, token: str | None) -> Principal:
    """The principal a bearer token stands for; ``Unauthenticated`` if it is not valid."""
    if not token or len(token) > 256:
        raise Unauthenticated("a valid bearer token is required")
    if session_match := _SESSION.match(token):
        return await _authenticate_session(session, session_match.group(1), token)
    match = _TOKEN.match(token)
    token_id = match.group(1) if match else BOOTSTRAP_TOKEN_ID
    row = await session.get(ApiToken, token_id)
    if row is None or row.revoked_at is not None:
        raise Unauthenticated("a valid bearer token is required")
    if not hmac.compare_digest(row.token_hash, hash_token(token)):
        raise Unauthenticated("a valid bearer token is required")
    return Principal(role=row.role, robot_id=row.robot_id, token_id=row.id)  # type: ignore[arg-type]


async def _authenticate_session(session: AsyncSession, session_id: str, token: str) -> Principal:
    expired = Unauthenticated("the session has ended (expired or signed out); sign in again")
    found = (
        await session.execute(
            select(UserSession, User)
            .join(User, User.id == UserSession.user_id)
            .where(UserSession.id == session_id)
        )
    ).first()
    if found is None:
        raise Unauthenticated("a valid bearer token is required")
    row, user = found
    if not hmac.compare_digest(row.token_hash, hash_token(token)):
        raise Unauthenticated("a valid bearer token is required")
    if row.revoked_at is not None or row.expires_at <= utcnow() or user.disabled_at is not None:
        raise expired
    return Principal(
        role=user.role,  # type: ignore[arg-type]
        robot_id=None,
        token_id=SESSION_PREFIX + row.id,
        username=user.username,
        expires_at=row.expires_at,
    )


async def valid_token_ids(session: AsyncSession, token_ids: Collection[str]) -> set[str]:
    """The ids among ``token_ids`` of credentials still valid: tokens and sessions."""
    session_ids = {t.removeprefix(SESSION_PREFIX) for t in token_ids if t[:2] == SESSION_PREFIX}
    query = select(ApiToken.id).where(ApiToken.id.in_(token_ids), ApiToken.revoked_at.is_(None))
    valid = set((await session.scalars(query)).all())
    if session_ids:
        live = (
            select(UserSession.id)
            .join(User, User.id == UserSession.user_id)
            .where(
                UserSession.id.in_(session_ids),
                UserSession.revoked_at.is_(None),
                UserSession.expires_at > utcnow(),
                User.disabled_at.is_(None),
            )
        )
        valid |= {SESSION_PREFIX + s for s in (await session.scalars(live)).all()}
    return valid


async def revoke_token(session: AsyncSession, token_id: str) -> bool:
    row = await session.get(ApiToken, token_id)
    if row is None or row.revoked_at is not None:
        return False
    row.revoked_at = utcnow()
    return True


async def list_tokens(session: AsyncSession) -> list[ApiToken]:
    return list((await session.scalars(select(ApiToken).order_by(ApiToken.created_at))).all())


def require_role(principal: Principal, *roles: Role) -> Principal:
    """``Forbidden`` unless the principal has one of ``roles``.

    Admin implies staff, and staff implies viewer (reading)."""
    allowed = set(roles)
    if "viewer" in allowed:
        allowed |= {"staff"}
    if "staff" in allowed:
        allowed |= {"admin"}
    if principal.role not in allowed:
        raise Forbidden(
            f"this needs the {' or '.join(sorted(allowed))} role; the token is {principal.role}"
        )
    return principal


class TokenCache:
    """Principals of recently verified tokens, keyed by the token's SHA-256.

    Saves a database round trip per request. A revoked token keeps working for at
    most ``ttl_s`` on a dispatcher that saw it just before (revocation is rare,
    requests are not).
    """

    def __init__(
        self,
        *,
        ttl_s: float = 10.0,
        max_entries: int = 10_000,
        clock: Callable[[], float] = time.monotonic,
    ) -> None:
        self.ttl_s = ttl_s
        self.max_entries = max_entries
        self._clock = clock
        self._entries: dict[str, tuple[Principal, float]] = {}
        # signed out here: a verification that read the session before the sign-out
        # wrote it must not put it back (until the entry would have expired anyway)
        self._dropped: dict[str, float] = {}

    def get(self, token: str) -> Principal | None:
        key = hash_token(token)
        hit = self._entries.get(key)
        if hit is None:
            return None
        if hit[1] <= self._clock() or hit[0].expired(utcnow()):
            del self._entries[key]
            return None
        return hit[0]

    def drop(self, token: str) -> None:
        """Forget ``token`` now (a signed-out session), so this process refuses it at once,
        and keep any verification still under way from caching it again."""
        key = hash_token(token)
        self._entries.pop(key, None)
        now = self._clock()
        self._dropped = {k: t for k, t in self._dropped.items() if t > now}
        if len(self._dropped) < self.max_entries:
            self._dropped[key] = now + self.ttl_s

    def put(self, token: str, principal: Principal) -> None:
        key = hash_token(token)
        if self._dropped.get(key, 0.0) > self._clock():
            return  # read before its sign-out: the database refuses it from now on
        if len(self._entries) >= self.max_entries:
            self._entries.clear()  # bounded memory; the next requests simply re-verify
        self._entries[key] = (principal, self._clock() + self.ttl_s)
