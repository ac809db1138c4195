"""Handing an OpenID Connect sign-in to a dashboard tab (viser cannot send the browser
anywhere, so the person signs in in a new tab and the dashboard tab picks it up).

1. The dashboard registers a handoff with its own credential: a one-time nonce
   (32 random bytes) bound to that credential's id, pending for ``PENDING_TTL_S``.
2. The person opens ``/auth/oidc/login?handoff=NONCE`` in a new browser tab and
   signs in at the provider; the callback binds the new session to the nonce
   (or the refusal, so the dashboard can say why).
3. The dashboard claims the nonce with the same credential: the session once,
   within ``BOUND_TTL_S``; then the handoff is gone. Another credential, an
   unknown, expired or claimed nonce are all the same "no such handoff".

Handoffs live in the dispatcher process, as OIDC sign-ins in progress do
(``server.oidc``): the provider's callback and the claim must reach the process
that started them.
"""

from __future__ import annotations

import secrets
import time
from collections.abc import Callable
from dataclasses import dataclass

from server.accounts import SignedIn
from server.domain.errors import AuthError, NotFound

PENDING_TTL_S = 600.0  # [s] as long as a sign-in at the provider may take (server.oidc)
BOUND_TTL_S = 60.0  # [s] a signed-in session waits this long for its dashboard to claim it
MAX_HANDOFFS = 10_000


class UnknownHandoff(NotFound):
    """404, the same for an unknown, expired, claimed or another credential's nonce."""

    def __init__(self) -> None:
        super().__init__("sign-in handoff", "")
        self.reason = (
            "no such sign-in handoff: it expired, was claimed already, or was registered "
            "with another credential; start the sign-in again from the dashboard"
        )
        self.args = (self.reason,)


@dataclass(slots=True)
class _Handoff:
    owner: str  # the registering credential's token id
    expires_s: float
    signed: SignedIn | None = None
    refused: AuthError | None = None


@dataclass(frozen=True, slots=True)
class Claimed:
    """What a claim finds: nothing yet (pending), the session, or why it was refused."""

    signed: SignedIn | None = None
    refused: AuthError | None = None


class HandoffStore:
    def __init__(self, *, clock: Callable[[], float] = time.monotonic) -> None:
        self._clock = clock
        self._handoffs: dict[str, _Handoff] = {}

    def register(self, owner: str) -> tuple[str, float]:
        """A new nonce for ``owner`` and its lifetime [s]; expired handoffs go first,
        and the sessions of those never claimed are returned by ``expired``."""
        if len(self._handoffs) >= MAX_HANDOFFS:
            # bounded memory: the oldest handoffs must start again
            for nonce in list(self._handoffs)[: MAX_HANDOFFS // 2]:
                del self._handoffs[nonce]
        nonce = secrets.token_urlsafe(32)
        self._handoffs[nonce] = _Handoff(owner, self._clock() + PENDING_TTL_S)
        return nonce, PENDING_TTL_S

    def expired(self) -> list[SignedIn]:
        """Forget expired handoffs; the sessions bound to them, never claimed, to revoke."""
        now = self._clock()
        gone = [n for n, h in self._handoffs.items() if h.expires_s <= now]
        unclaimed = []
        for nonce in gone:
            handoff = self._handoffs.pop(nonce)
            if handoff.signed is not None:
                unclaimed.append(handoff.signed)
        return unclaimed

    def pending(self, nonce: str) -> bool:
        """True if ``nonce`` waits for a sign-in (the login link is still good)."""
        handoff = self._handoffs.get(nonce)
        return (
            handoff is not None
            and handoff.signed is None
            and handoff.refused is None
            and handoff.expires_s > self._clock()
        )

    def bind(self, nonce: str, signed: SignedIn) -> bool:
        """Give the session to the handoff; False if it is no longer pending (the
        caller revokes the session then)."""
        if not self.pending(nonce):
            return False
        handoff = self._handoffs[nonce]
        handoff.signed = signed
        handoff.expires_s = self._clock() + BOUND_TTL_S
        return True

    def refuse(self, nonce: str, error: AuthError) -> None:
        """Tell the handoff's dashboard why the sign-in failed."""
        if self.pending(nonce):
            handoff = self._handoffs[nonce]
            handoff.refused = error
            handoff.expires_s = self._clock() + BOUND_TTL_S

    def claim(self, nonce: str, owner: str) -> Claimed:
        """The handoff's outcome for its own credential, once; ``NotFound`` otherwise."""
        handoff = self._handoffs.get(nonce)
        if handoff is None or handoff.owner != owner or handoff.expires_s <= self._clock():
            raise UnknownHandoff
        if handoff.signed is None and handoff.refused is None:
            return Claimed()
        del self._handoffs[nonce]
        return Claimed(handoff.signed, handoff.refused)
