"""Personal accounts: people who sign in, their Argon2 password hashes and sessions.

A password is hashed with Argon2id (``pwdlib``, OWASP's parameters) and
only the hash is stored; passwords are never logged. Signing in
(``check_sign_in``, then ``record_sign_in``) checks the password, counts failures
and locks the account for ``LoginPolicy.lockout_s`` after ``max_failures`` in a
row; a locked account is refused before its password is checked
(``TooManyAttempts``, 429). A success
issues a session bearer ``tfs_<id>_<secret>`` valid for ``session_ttl_s``
(``server.security`` authenticates it); ``end_session`` revokes it.
"""

from __future__ import annotations

import asyncio
import re
import secrets
from dataclasses import dataclass
from datetime import datetime, timedelta
from functools import lru_cache
from typing import Literal, get_args

from pwdlib import PasswordHash
from pwdlib.hashers.argon2 import Argon2Hasher
from sqlalchemy import select, update
from sqlalchemy.ext.asyncio import AsyncSession

from server.db.models import User, UserSession, utcnow
from server.domain.errors import (
    Forbidden,
    InvalidRequest,
    NotFound,
    TooManyAttempts,
    Unauthenticated,
)
from server.security import hash_token

UserRole = Literal["staff", "admin"]
USER_ROLES: tuple[UserRole, ...] = get_args(UserRole)
USERNAME = re.compile(r"^[a-z0-9][a-z0-9._@-]{0,47}$")  # "user:" + name fits created_by
MIN_PASSWORD_LENGTH = 12  # [chars]
MAX_PASSWORD_LENGTH = 256  # [chars] bounds the hashing work one request can ask for
WRONG = "wrong username or password"


@dataclass(frozen=True, slots=True)
class LoginPolicy:
    """How long sessions last and how failed sign-ins are slowed and locked."""

    session_ttl_s: float = 8 * 3600.0
    max_failures: int = 5
    lockout_s: float = 900.0
    slowdown_s: float = 0.5  # [s] added per failure in a row, up to max_failures


@dataclass(frozen=True, slots=True)
class SignedIn:
    """A new session: the bearer (shown once, never stored) and whose it is."""

    token: str
    session_id: str
    username: str
    role: UserRole
    expires_at: datetime


@lru_cache(maxsize=1)
def hasher() -> PasswordHash:
    """Argon2id at OWASP's first recommended setting (19 MiB, 2 passes, 1 lane): about a
    fifth of pwdlib's default cost (64 MiB, 3 passes), so a shared two-core server
    keeps serving rides while people sign in; still memory-hard. Hashes made with
    other parameters verify all the same (they are in the hash)."""
    return PasswordHash((Argon2Hasher(memory_cost=19_456, time_cost=2, parallelism=1),))


@lru_cache(maxsize=1)
def _dummy_hash() -> str:
    # An unknown name costs one verification too, so timing does not tell names apart.
    return hasher().hash(secrets.token_urlsafe(16))


def check_username(username: str) -> str:
    if not USERNAME.match(username):
        raise InvalidRequest(
            "username",
            f"username {username[:80]!r} must be 1-48 lowercase letters, digits or ._@- "
            "and start with a letter or digit",
        )
    return username


def check_password(password: str) -> str:
    if not MIN_PASSWORD_LENGTH <= len(password) <= MAX_PASSWORD_LENGTH:
        raise InvalidRequest(
            "password",
            f"a password must be {MIN_PASSWORD_LENGTH} to {MAX_PASSWORD_LENGTH} characters "
            f"(this one is {len(password)})",
        )
    return password


def check_role(role: str) -> UserRole:
    if role not in USER_ROLES:
        raise InvalidRequest("role", f"unknown role {role!r}; use one of {', '.join(USER_ROLES)}")
    return role  # type: ignore[return-value]


async def hash_password(password: str) -> str:
    """Argon2id, off the event loop (it takes tens of milliseconds by design)."""
    return await asyncio.to_thread(hasher().hash, check_password(password))


async def find_user(session: AsyncSession, username: str) -> User | None:
    return await session.scalar(select(User).where(User.username == username))


async def create_user(
    session: AsyncSession,
    username: str,
    *,
    role: str,
    password: str | None = None,
    oidc_subject: str | None = None,
) -> User:
    check_username(username)
    user = User(username=username, role=check_role(role), oidc_subject=oidc_subject)
    if password is not None:
        user.password_hash = await hash_password(password)
    if await find_user(session, username) is not None:
        raise InvalidRequest("username", f"a user named {username!r} exists already")
    user.failed_logins = 0
    session.add(user)
    await session.flush()
    return user


async def _existing(session: AsyncSession, username: str) -> User:
    user = await find_user(session, username)
    if user is None:
        raise NotFound("user", username)
    return user


async def revoke_sessions(session: AsyncSession, user_id: int) -> None:
    await session.execute(
        update(UserSession)
        .where(UserSession.user_id == user_id, UserSession.revoked_at.is_(None))
        .values(revoked_at=utcnow())
    )


async def set_password(session: AsyncSession, username: str, password: str) -> User:
    """A new password; the person's sessions end and a lock is lifted."""
    user = await _existing(session, username)
    user.password_hash = await hash_password(password)
    user.failed_logins = 0
    user.locked_until = None
    await revoke_sessions(session, user.id)
    return user


async def disable_user(session: AsyncSession, username: str) -> User:
    """The person can no longer sign in, and every session of theirs ends."""
    user = await _existing(session, username)
    if user.disabled_at is None:
        user.disabled_at = utcnow()
    await revoke_sessions(session, user.id)
    return user


async def list_users(session: AsyncSession) -> list[User]:
    return list((await session.scalars(select(User).order_by(User.username))).all())


def locked_for_s(user: User, now: datetime) -> float:
    if user.locked_until is None or user.locked_until <= now:
        return 0.0
    return (user.locked_until - now).total_seconds()


def _locked(username: str, wait_s: float) -> TooManyAttempts:
    return TooManyAttempts(
        f"too many failed sign-ins for {username!r}: the account is locked for "
        f"{wait_s:.0f} s more (an administrator can lift it with a new password)",
        wait_s,
    )


async def open_session(
    session: AsyncSession, user: User, *, method: str, policy: LoginPolicy
) -> SignedIn:
    now = utcnow()
    session_id = secrets.token_hex(6)
    token = f"tfs_{session_id}_{secrets.token_urlsafe(32)}"
    expires_at = now + timedelta(seconds=policy.session_ttl_s)
    session.add(
        UserSession(
            id=session_id,
            token_hash=hash_token(token),
            user_id=user.id,
            method=method,
            created_at=now,
            expires_at=expires_at,
        )
    )
    user.last_login_at = now
    await session.flush()
    return SignedIn(token, session_id, user.username, check_role(user.role), expires_at)


@dataclass(frozen=True, slots=True)
class Refused:
    """A failed sign-in: why, and how long to hold the answer (the slow-down)."""

    error: Unauthenticated | TooManyAttempts
    delay_s: float


@dataclass(frozen=True, slots=True)
class Attempt:
    """A checked password: whose account (None: no such password account) and whether
    it matched. Checked outside any transaction, so hashing never holds a write lock."""

    user_id: int | None
    matched: bool


async def check_sign_in(session: AsyncSession, username: str, password: str) -> Attempt | Refused:
    """Verify the password (Argon2, tens of ms); a locked account is refused first."""
    user = await find_user(session, username)
    if user is not None and (wait_s := locked_for_s(user, utcnow())) > 0:
        return Refused(_locked(username, wait_s), 0.0)
    stored = user.password_hash if user is not None and user.password_hash else None
    # No stored password is longer; a longer one is wrong, after the same work.
    fits = len(password) <= MAX_PASSWORD_LENGTH
    candidate = password if fits else password[:MAX_PASSWORD_LENGTH]
    matched = await asyncio.to_thread(hasher().verify, candidate, stored or _dummy_hash())
    ok = matched and fits and stored is not None
    return Attempt(user.id if user is not None and stored else None, ok)


async def record_sign_in(
    session: AsyncSession, attempt: Attempt, *, policy: LoginPolicy
) -> SignedIn | Refused:
    """Count a failure (locking at the limit) or open a session, under a row lock, so
    concurrent guesses are all counted."""
    if attempt.user_id is None:
        return Refused(Unauthenticated(WRONG), policy.slowdown_s)
    user = await session.get(User, attempt.user_id, with_for_update=True)
    if user is None:
        return Refused(Unauthenticated(WRONG), policy.slowdown_s)
    now = utcnow()
    if (wait_s := locked_for_s(user, now)) > 0:  # locked by a concurrent guess meanwhile
        return Refused(_locked(user.username, wait_s), 0.0)
    if not attempt.matched:
        user.failed_logins += 1
        if user.failed_logins >= policy.max_failures:
            user.failed_logins = 0
            user.locked_until = now + timedelta(seconds=policy.lockout_s)
            return Refused(_locked(user.username, policy.lockout_s), 0.0)
        return Refused(Unauthenticated(WRONG), policy.slowdown_s * user.failed_logins)
    if user.disabled_at is not None:
        return Refused(Unauthenticated(f"the account {user.username!r} is disabled"), 0.0)
    user.failed_logins = 0
    user.locked_until = None
    return await open_session(session, user, method="password", policy=policy)


async def sign_in(
    session: AsyncSession, username: str, password: str, *, policy: LoginPolicy
) -> SignedIn | Refused:
    """``check_sign_in`` then ``record_sign_in`` in one transaction (for commands, tests)."""
    attempt = await check_sign_in(session, username, password)
    if isinstance(attempt, Refused):
        return attempt
    return await record_sign_in(session, attempt, policy=policy)


async def end_session(session: AsyncSession, session_id: str) -> bool:
    row = await session.get(UserSession, session_id)
    if row is None or row.revoked_at is not None:
        return False
    row.revoked_at = utcnow()
    return True


async def sign_in_federated(
    session: AsyncSession, *, subject: str, username: str, role: str, policy: LoginPolicy
) -> SignedIn:
    """A session for a person the identity provider vouched for; created on first sign-in.

    The role is the provider's at every sign-in. A name already taken by another
    account is refused: joining them by name would let one account take over another.
    """
    user = await session.scalar(select(User).where(User.oidc_subject == subject))
    if user is None:
        if not USERNAME.match(username):
            raise Forbidden(
                f"the identity provider names you {username[:80]!r}, which is not a valid "
                "TowFleet name (1-48 lowercase letters, digits or ._@-); ask your IT department"
            )
        if await find_user(session, username) is not None:
            raise Forbidden(
                f"the name {username!r} belongs to another TowFleet account; an "
                "administrator must disable or rename that account first"
            )
        user = await create_user(session, username, role=role, oidc_subject=subject)
    elif user.disabled_at is not None:
        raise Unauthenticated(f"the account {user.username!r} is disabled")
    user.role = check_role(role)
    return await open_session(session, user, method="oidc", policy=policy)
