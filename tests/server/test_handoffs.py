"""Dashboard sign-in handoffs (``server.handoffs``) on a clock the test moves."""

from __future__ import annotations

from datetime import UTC, datetime

import pytest

from server.accounts import SignedIn
from server.domain.errors import Forbidden
from server.handoffs import BOUND_TTL_S, PENDING_TTL_S, HandoffStore, UnknownHandoff

NURSE = SignedIn("tfs_x", "abc123def456", "nina", "staff", datetime(2030, 1, 1, tzinfo=UTC))


class Clock:
    def __init__(self) -> None:
        self.now_s = 1000.0

    def __call__(self) -> float:
        return self.now_s


def test_a_handoff_is_claimed_once_by_its_own_credential() -> None:
    clock = Clock()
    store = HandoffStore(clock=clock)
    nonce, ttl_s = store.register("dash01")
    assert ttl_s == PENDING_TTL_S and len(nonce) >= 43  # 32 random bytes, base64
    assert store.register("dash01")[0] != nonce
    assert store.claim(nonce, "dash01").signed is None  # pending
    assert store.bind(nonce, NURSE)
    assert not store.bind(nonce, NURSE)  # no longer pending: one session per handoff
    with pytest.raises(UnknownHandoff) as stolen:
        store.claim(nonce, "other1")
    assert stolen.value.reason.startswith("no such sign-in handoff: it expired")
    assert store.claim(nonce, "dash01").signed == NURSE
    with pytest.raises(UnknownHandoff):
        store.claim(nonce, "dash01")  # once


def test_an_unclaimed_session_is_handed_back_to_revoke_when_it_expires() -> None:
    clock = Clock()
    store = HandoffStore(clock=clock)
    bound, _ = store.register("dash01")
    refused, _ = store.register("dash01")
    waiting, _ = store.register("dash01")
    store.bind(bound, NURSE)
    store.refuse(refused, Forbidden("no TowFleet role"))
    clock.now_s += BOUND_TTL_S - 1
    assert store.expired() == []
    clock.now_s += 1
    assert store.expired() == [NURSE]  # the bound one, never claimed: revoke it
    assert store.pending(waiting)  # a pending one lasts PENDING_TTL_S
    with pytest.raises(UnknownHandoff):
        store.claim(refused, "dash01")
    clock.now_s += PENDING_TTL_S
    assert not store.pending(waiting)
    assert store.expired() == []
