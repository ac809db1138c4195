"""What the sign-in routes call: password sign-in with its slow-down, sign-out, the users.

Each call owns its transactions. A password is checked in a read session (Argon2
never holds SQLite's write lock); the outcome is then recorded in a short write
under a row lock, and a refused sign-in's failure count is committed before the
answer is held back (``LoginPolicy.slowdown_s`` per failure in a row), so
concurrent guesses are all counted.
"""

from __future__ import annotations

import asyncio
import logging

from server.accounts import (
    Attempt,
    LoginPolicy,
    Refused,
    SignedIn,
    check_sign_in,
    end_session,
    failures_of,
    list_users,
    purge_ended,
    record_sign_in,
    sign_in_federated,
)
from server.db.models import SignInFailure, User
from server.db.session import Database
from server.domain.errors import InvalidRequest
from server.oidc import OidcIdentity
from server.security import SESSION_PREFIX, Principal, TokenCache
from server.settings import Settings

log = logging.getLogger("towfleet.dispatcher")
MAX_SLOWDOWN_S = 5.0  # [s] a refused sign-in is never held longer


def login_policy(settings: Settings) -> LoginPolicy:
    return LoginPolicy(
        session_ttl_s=settings.session_hours * 3600.0,
        max_failures=settings.login_max_failures,
        lockout_s=settings.login_lockout_s,
        slowdown_s=settings.login_slowdown_s,
    )


class AccountService:
    def __init__(self, *, db: Database, tokens: TokenCache, policy: LoginPolicy) -> None:
        self.db = db
        self.tokens = tokens
        self.policy = policy

    async def sign_in(self, username: str, password: str) -> SignedIn:
        """A new session, or raise ``Unauthenticated`` (slowed) / ``TooManyAttempts``."""
        async with self.db.read() as session:
            outcome: Attempt | Refused | SignedIn = await check_sign_in(session, username, password)
        if isinstance(outcome, Attempt):
            async with self.db.write() as session:
                outcome = await record_sign_in(session, outcome, policy=self.policy)
        if isinstance(outcome, Refused):
            log.info("sign-in refused for %r: %s", username[:64], outcome.error.reason)
            await asyncio.sleep(min(outcome.delay_s, MAX_SLOWDOWN_S))
            raise outcome.error
        log.info("user %s signed in (session %s)", outcome.username, outcome.session_id)
        return outcome

    async def sign_in_oidc(self, identity: OidcIdentity) -> SignedIn:
        async with self.db.write() as session:
            signed = await sign_in_federated(
                session,
                subject=identity.subject,
                username=identity.username,
                role=identity.role,
                policy=self.policy,
            )
        log.info("user %s signed in through OpenID Connect", signed.username)
        return signed

    async def sign_out(self, principal: Principal, token: str) -> None:
        if principal.username is None or not principal.token_id.startswith(SESSION_PREFIX):
            raise InvalidRequest(
                "Authorization",
                "a machine token is not signed out; revoke it with `towfleet tokens revoke ID`",
            )
        async with self.db.write() as session:
            await end_session(session, principal.token_id.removeprefix(SESSION_PREFIX))
        self.tokens.drop(token)
        log.info("user %s signed out", principal.username)

    async def revoke(self, session_id: str) -> None:
        """End a session nobody holds the bearer of (an unclaimed dashboard handoff)."""
        async with self.db.write() as session:
            await end_session(session, session_id)

    async def users(self) -> list[tuple[User, SignInFailure | None]]:
        """Every account, with its name's failed sign-ins (None: none in a row)."""
        async with self.db.read() as session:
            users = await list_users(session)
            failures = await failures_of(session, [u.username for u in users])
        return [(u, failures.get(u.username)) for u in users]

    async def purge(self, *, keep_s: float) -> tuple[int, int]:
        """Delete sessions ended ``keep_s`` ago and forgotten failure counts."""
        async with self.db.write() as session:
            purged = await purge_ended(session, keep_s=keep_s, lockout_s=self.policy.lockout_s)
        if any(purged):
            log.info("purged %d ended sessions and %d old sign-in failure counts", *purged)
        return purged

    async def run_purge(self, *, interval_s: float, keep_s: float) -> None:
        """``purge`` every ``interval_s`` until cancelled; a failed one is retried next time."""
        while True:
            try:
                await self.purge(keep_s=keep_s)
            except Exception:
                log.exception("purging ended sessions failed; retrying")
            await asyncio.sleep(interval_s)
