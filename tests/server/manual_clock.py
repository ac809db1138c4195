"""A ``LinkClock`` the test moves by hand: link rules asserted exactly, without sleeping.

Only the link's rules (heartbeats, timeouts, state rate, backoff) run on it; the
sockets between the two ends are real, so a test still waits for a frame to
arrive (a poll with a deadline), but never for time to pass.
"""

from __future__ import annotations

import asyncio
import contextlib
import heapq
import itertools
from collections.abc import Awaitable
from dataclasses import dataclass, field
from typing import Any, TypeVar

T = TypeVar("T")
# Loop passes after a timer fires: enough for the woken task to run up to its next
# await on the clock (send a frame, arm the next timer) before time moves on.
SETTLE_PASSES = 20


@dataclass(order=True)
class Timer:
    deadline_s: float
    seq: int
    started_s: float = field(compare=False)
    future: asyncio.Future[None] = field(compare=False, repr=False)

    @property
    def duration_s(self) -> float:
        return self.deadline_s - self.started_s


class ManualClock:
    """Time starts at 0 and moves only in ``advance``; timers fire in deadline order."""

    def __init__(self) -> None:
        self.now_s = 0.0
        self._timers: list[Timer] = []
        self._seq = itertools.count()

    def pending(self) -> list[Timer]:
        """Timers armed and not yet fired or cancelled, earliest first."""
        return sorted(t for t in self._timers if not t.future.done())

    def deadlines(self) -> set[float]:
        return {t.deadline_s for t in self.pending()}

    async def sleep(self, seconds: float) -> None:
        timer = self._arm(seconds)
        try:
            await timer.future
        finally:
            timer.future.cancel()  # a cancelled sleep leaves no timer behind

    async def wait_for(self, aw: Awaitable[T], timeout_s: float) -> T:
        task = asyncio.ensure_future(aw)
        timer = self._arm(timeout_s)
        either: set[asyncio.Future[Any]] = {task, timer.future}
        try:
            await asyncio.wait(either, return_when=asyncio.FIRST_COMPLETED)
        except asyncio.CancelledError:
            task.cancel()
            raise
        finally:
            timer.future.cancel()
        if task.done():
            return task.result()
        task.cancel()
        with contextlib.suppress(asyncio.CancelledError):
            await task
        raise TimeoutError

    async def advance(self, seconds: float) -> None:
        """Move ``seconds`` on, firing each timer due at its own deadline, in order."""
        await self.advance_to(self.now_s + seconds)

    async def advance_to(self, target: float) -> None:
        """Move to ``target`` (a timer's own deadline, say) the same way."""
        while self._timers and self._timers[0].deadline_s <= target:
            timer = heapq.heappop(self._timers)
            if timer.future.done():
                continue
            self.now_s = timer.deadline_s
            timer.future.set_result(None)
            await _settle()
        self.now_s = target
        await _settle()

    def _arm(self, seconds: float) -> Timer:
        future = asyncio.get_running_loop().create_future()
        timer = Timer(self.now_s + max(seconds, 0.0), next(self._seq), self.now_s, future)
        heapq.heappush(self._timers, timer)
        return timer


async def _settle() -> None:
    for _ in range(SETTLE_PASSES):
        await asyncio.sleep(0)
