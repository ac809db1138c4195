"""Personal accounts: people who sign in, their Argon2 password hashes and sessions.

A password is hashed with Argon2id (``pwdlib``, OWASP's parameters) and
only the hash is stored; passwords are never logged. Signing in
(``check_sign_in``, then ``record_sign_in``) checks the password, counts failures
per name and locks the name for ``LoginPolicy.lockout_s`` after ``max_failures``
in a row; a locked name is refused before its password is checked
(``TooManyAttempts``, 429). A name no account has is counted, slowed and locked in
the same steps, so the answers and their timing do not tell which names exist. A
success issues a session bearer ``tfs_<id>_<secret>`` valid for ``session_ttl_s``
(``server.security`` authenticates it); ``end_session`` revokes it, and
``purge_ended`` deletes sessions and failure counts nobody needs any more.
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
from sqlalchemy import delete, select, update
from sqlalchemy.dialects.postgresql import insert as postgresql_insert
from sqlalchemy.dialects.sqlite import insert as sqlite_insert
from sqlalchemy.ext.asyncio import AsyncSession

from server.db.models import SignInFailure, User, UserSession, utcnow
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
    await session.execute(delete(SignInFailure).where(SignInFailure.username == username))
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


def locked_for_s(failure: SignInFailure | None, now: datetime) -> float:
    if failure is None or failure.locked_until is None or failure.locked_until <= now:
        return 0.0
    return (failure.locked_until - now).total_seconds()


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
    """A checked password: the name tried, whose account (None: no such password
    account) and whether it matched. Checked outside any transaction, so hashing
    never holds a write lock."""

    username: str
    user_id: int | None
    matched: bool


async def check_sign_in(session: AsyncSession, username: str, password: str) -> Attempt | Refused:
    """Verify the password (Argon2, tens of ms); a locked name is refused first,
    whether an account has it or not."""
    failure = await session.get(SignInFailure, username)
    if (wait_s := locked_for_s(failure, utcnow())) > 0:
        return Refused(_locked(username, wait_s), 0.0)
    user = await find_user(session, username)
    stored = user.password_hash if user is not None and user.password_hash else None
    # No stored password is longer; a longer one is wrong, after the same work.
    fits = len(password) <= MAX_PASSWORD_LENGTH
    candidate = password if fits else password[:MAX_PASSWORD_LENGTH]
    matched = await asyncio.to_thread(hasher().verify, candidate, stored or _dummy_hash())
    ok = matched and fits and stored is not None
    return Attempt(username, user.id if user is not None and stored else None, ok)


async def _failures_for_update(session: AsyncSession, username: str) -> SignInFailure:
    """The name's failure row under a row lock, created (empty) if it has none yet;
    concurrent first failures of one name meet at the primary key, not in a race."""
    row = await session.get(SignInFailure, username, with_for_update=True)
    if row is not None:
        return row
    dialect = session.bind.dialect.name if session.bind is not None else "sqlite"
    insert = postgresql_insert if dialect == "postgresql" else sqlite_insert
    await session.execute(
        insert(SignInFailure)
        .values(username=username, failed_logins=0, last_failed_at=utcnow())
        .on_conflict_do_nothing(index_elements=["username"])
    )
    row = await session.get(SignInFailure, username, with_for_update=True, populate_existing=True)
    assert row is not None  # inserted just now, or by the concurrent guess
    return row


def _count_failure(failure: SignInFailure, now: datetime, policy: LoginPolicy) -> Refused:
    """One more failure in a row (a run older than ``lockout_s`` is forgotten first);
    the one at ``max_failures`` locks the name for ``lockout_s``."""
    if failure.failed_logins and now - failure.last_failed_at >= timedelta(
        seconds=policy.lockout_s
    ):
        failure.failed_logins = 0
    failure.failed_logins += 1
    failure.last_failed_at = now
    if failure.failed_logins >= policy.max_failures:
        failure.failed_logins = 0
        failure.locked_until = now + timedelta(seconds=policy.lockout_s)
        return Refused(_locked(failure.username, policy.lockout_s), 0.0)
    return Refused(Unauthenticated(WRONG), policy.slowdown_s * failure.failed_logins)


async def record_sign_in(
    session: AsyncSession, attempt: Attempt, *, policy: LoginPolicy
) -> SignedIn | Refused:
    """Count a failure (locking at the limit) or open a session, under a row lock on
    the name, so concurrent guesses are all counted. A name without an account takes
    the same steps as one with an account: the answers and their delays are the same."""
    now = utcnow()
    if not attempt.matched:
        counted = await _failures_for_update(session, attempt.username)
        if (wait_s := locked_for_s(counted, now)) > 0:  # locked by a concurrent guess
            return Refused(_locked(attempt.username, wait_s), 0.0)
        return _count_failure(counted, now, policy)
    failure = await session.get(SignInFailure, attempt.username, with_for_update=True)
    if (wait_s := locked_for_s(failure, now)) > 0:
        return Refused(_locked(attempt.username, wait_s), 0.0)
    user = await session.get(User, attempt.user_id, with_for_update=True)
    if user is None:  # matched implies an account; gone only if deleted meanwhile
        return Refused(Unauthenticated(WRONG), policy.slowdown_s)
    if user.disabled_at is not None:
        return Refused(Unauthenticated(f"the account {user.username!r} is disabled"), 0.0)
    if failure is not None:
        await session.delete(failure)
    return await open_session(session, user, method="password", policy=policy)


async def sign_in(
    session: AsyncSession, username: str, password: str, *, policy: LoginPolicy
) -> SignedIn | Refused:
    """``check_sign_in`` then ``record_sign_in`` in one transaction (for commands, tests)."""
    attempt = await check_sign_in(session, username, password)
    if isinstance(attempt, Refused):
        return attempt
    return await record_sign_in(session, attempt, policy=policy)


async def failures_of(session: AsyncSession, usernames: list[str]) -> dict[str, SignInFailure]:
    """The failure rows of these names (for the admins' view of locks)."""
    if not usernames:
        return {}
    rows = await session.scalars(select(SignInFailure).where(SignInFailure.username.in_(usernames)))
    return {row.username: row for row in rows}


async def end_session(session: AsyncSession, session_id: str) -> bool:
    row = await session.get(UserSession, session_id)
    if row is None or row.revoked_at is not None:
        return False
    row.revoked_at = utcnow()
    return True


async def purge_ended(
    session: AsyncSession, *, keep_s: float, lockout_s: float, now: datetime | None = None
) -> tuple[int, int]:
    """Delete sessions that expired or were revoked more than ``keep_s`` ago (kept that
    long, a late bearer still hears "the session has ended"), and failure counts that
    are forgotten already (``lockout_s`` after the last failure, no lock in force).
    Returns how many sessions and failure rows went."""
    now = now or utcnow()
    ended_before = now - timedelta(seconds=keep_s)
    sessions = await session.execute(
        delete(UserSession).where(
            (UserSession.expires_at <= ended_before) | (UserSession.revoked_at <= ended_before)
        )
    )
    failures = await session.execute(
        delete(SignInFailure).where(
            SignInFailure.last_failed_at <= now - timedelta(seconds=lockout_s),
            SignInFailure.locked_until.is_(None) | (SignInFailure.locked_until <= now),
        )
    )
    return _count(sessions), _count(failures)


def _count(result: object) -> int:
    return int(getattr(result, "rowcount", 0) or 0)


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
