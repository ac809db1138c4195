"""A tab's OpenID Connect sign-in, on the dashboard's loop: register a handoff with
the dashboard's own credential, show its link, and claim the session once the person
has signed in in the other browser tab (``server.handoffs`` says why it goes so).

A handoff expires (10 min); then the next one is offered. A refusal (no TowFleet
role, the provider said no) is shown under the form and a new link offered. The
flow ends when a session is claimed, or when the tab cancels it (signed in by
password, closed).
"""

from __future__ import annotations

import asyncio
import logging

from web.client import ApiError, DispatcherClient, DispatcherError
from web.gui import HandoffWatcher
from web.models import Handoff, SignedIn

log = logging.getLogger(__name__)

POLL_S = 1.0  # [s] how often a tab asks whether its person signed in elsewhere
RETRY_S = 5.0  # [s] a handoff the dispatcher could not register is asked again


async def offer_handoffs(client: DispatcherClient, token: str, watcher: HandoffWatcher) -> None:
    """One handoff after another until one gives a session; the watcher's (GUI)
    calls run on worker threads. Without a provider (404) nothing is offered."""
    while True:
        try:
            handoff = await client.create_handoff(token)
        except ApiError as exc:
            if exc.status_code != 404:  # 404: no provider configured
                log.warning("dashboard: no OpenID Connect sign-in link: %s", exc.reason)
            return
        except DispatcherError:
            await asyncio.sleep(RETRY_S)
            continue
        await asyncio.to_thread(watcher.offer, handoff)
        outcome = await claimed(client, handoff, token)
        if isinstance(outcome, SignedIn):
            log.info("dashboard: %s signed in through OpenID Connect", outcome.username)
            await asyncio.to_thread(watcher.signed_in_elsewhere, outcome)
            return
        if outcome is not None:
            await asyncio.to_thread(watcher.refused, outcome)


async def claimed(client: DispatcherClient, handoff: Handoff, token: str) -> SignedIn | str | None:
    """The session, the refusal to show, or None once the handoff expired."""
    loop = asyncio.get_running_loop()
    deadline = loop.time() + handoff.expires_in_s
    while loop.time() < deadline:
        await asyncio.sleep(POLL_S)
        try:
            who = await client.claim_handoff(handoff.nonce, token)
        except ApiError as exc:
            return None if exc.status_code == 404 else f"not signed in: {exc.detail}"
        except DispatcherError:
            continue  # the dispatcher is away; the handoff may still be claimed
        if who is not None:
            return who
    return None
